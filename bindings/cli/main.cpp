// holocl: the command-line front end. It parses arguments and calls the library; no physics lives here.
#include <exception>
#include <iostream>

#include "cli.hpp"
#include "holocl/comm.hpp"
#include "holocl/error.hpp"
#include "holocl/version.hpp"

int main(int argc, char** argv) {
  using namespace holocl::cli;
  auto usage = [] {
    std::cerr << "usage: holocl <verb> [options]   (holocl <verb> --help for each verb's options)\n\nverbs:\n";
    for (const auto& [name, v] : verbs())
      std::cerr << "  " << name << std::string(12 - std::min<size_t>(11, name.size()), ' ') << v.summary << "\n";
  };
  if (argc < 2) {
    usage();
    return 2;
  }
  std::string verb = argv[1];
  if (verb == "--help" || verb == "-h" || verb == "help") {
    usage();
    return 0;
  }
  if (verb == "--version") {
    std::cout << holocl::version() << "\n";
    return 0;
  }
  auto it = verbs().find(verb);
  if (it == verbs().end()) {
    std::cerr << "holocl: unknown verb '" << verb << "'\n";
    usage();
    return 2;
  }
  // MPI is initialized only under an MPI launcher (Comm::world): a plain run never starts MPI's runtime.
  holocl::Comm world;
  std::string failure;
  try {
    world = holocl::Comm::world();
    if (world.size() > 1 && verb != "optimize")
      throw holocl::Error("mpirun", "only `holocl optimize` runs across ranks; run `holocl " + verb +
                                        "` as one process (without mpirun or with -np 1)");
    return it->second.run(argc - 2, argv + 2);
  } catch (const holocl::Error& e) {
    failure = "holocl " + verb + ": error: " + cli_message(e);
  } catch (const std::exception& e) {
    failure = "holocl " + verb + ": error: " + e.what();
  }
  // A rank that fails alone would leave the others waiting in a collective: the whole job ends with it.
  if (world.size() > 1) world.abort(1, failure);
  std::cerr << failure << "\n";
  return 1;
}
