// Replays the fuzz corpora in the normal build (no clang needed): every seed under test/fuzz/corpus/<target>/ and
// every saved finding under test/fuzz/regressions/<target>/ goes through the same target function as the libFuzzer
// harness (test/fuzz/targets.hpp), which must return or throw holocl::Error only. Seeds are valid files, so the
// readers must also accept them: a guard against damaged headers must not refuse real ones.
#define BOOST_TEST_MODULE fuzz_corpus
#include <boost/test/unit_test.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>

#include "fuzz/targets.hpp"

namespace fs = std::filesystem;
using namespace holocl;

namespace {

const fs::path kFuzz = fs::path(__FILE__).parent_path() / "fuzz";

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace

BOOST_AUTO_TEST_CASE(every_seed_and_finding_is_handled) {
  std::size_t replayed = 0;
  for (const auto& [name, target] : fuzz::targets()) {
    const auto seeds = files_in(kFuzz / "corpus" / name);
    BOOST_TEST(!seeds.empty(), "no seed corpus for " << name);
    std::vector<fs::path> all = seeds;
    for (const auto& f : files_in(kFuzz / "regressions" / name)) all.push_back(f);
    for (const auto& f : all) {
      BOOST_TEST_CONTEXT(name << ": " << f.filename().string()) {
        const std::string bytes = slurp(f);
        try {
          target(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
        } catch (const std::exception& e) {
          BOOST_ERROR("escaped the reader: " << e.what());
        }
        ++replayed;
      }
    }
  }
  BOOST_TEST_MESSAGE("replayed " << replayed << " inputs");
}

BOOST_AUTO_TEST_CASE(seed_files_are_accepted) {
  for (const auto& f : files_in(kFuzz / "corpus" / "exr_image")) BOOST_CHECK_NO_THROW(read_exr(f.string()));
  for (const auto& f : files_in(kFuzz / "corpus" / "exr_lightfield")) {
    const Optics prototype;
    BOOST_CHECK_NO_THROW(read_lightfield(f.string(), &prototype));
  }
  for (const auto& f : files_in(kFuzz / "corpus" / "png_file")) BOOST_CHECK_NO_THROW(read_png(f.string()));
  for (const auto& f : files_in(kFuzz / "corpus" / "pupil_text")) BOOST_CHECK_NO_THROW(parse_pupil(slurp(f)));
  for (const auto& f : files_in(kFuzz / "corpus" / "optics_json"))
    if (f.filename() != "unknown_key.json") BOOST_CHECK_NO_THROW(Optics::from_json(slurp(f)));
  // cmyk.jpg is there for the refusal path.
  for (const auto& f : files_in(kFuzz / "corpus" / "view_image"))
    if (f.filename() != "cmyk.jpg") BOOST_CHECK_NO_THROW(read_view_image(f.string()));
  for (const auto& f : files_in(kFuzz / "corpus" / "pfm_file")) BOOST_CHECK_NO_THROW(read_pfm(f.string()));
  for (const auto& f : files_in(kFuzz / "corpus" / "view_pattern")) {
    const std::string s = slurp(f);
    const std::size_t nl1 = s.find('\n'), nl2 = s.find('\n', nl1 + 1);
    const ViewPattern p = ViewPattern::parse(s.substr(0, nl1));
    BOOST_TEST(p.match(s.substr(nl1 + 1, nl2 - nl1 - 1)).has_value(),
               f.filename().string() << ": the name does not match its pattern");
  }
}
