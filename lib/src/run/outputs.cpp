#include "holocl/outputs.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "holocl/error.hpp"
#include "holocl/image.hpp"
#include "holocl/plot.hpp"
#include "holocl/png.hpp"

namespace bc = boost::compute;

namespace holocl {

namespace {
std::vector<std::string> channel_names(const Optics& o) {
  std::vector<std::string> n;
  for (std::size_t c = 0; c < o.channels(); ++c) n.push_back(o.channel_name(c));
  return n;
}

void write_text(const std::string& path, const std::string& text) {
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) throw Error(path, "cannot write (disk full or not writable?)");
  });
}

Image download_image(CoherentModel& m, const bc::buffer& b) {
  const Optics& o = m.optics();
  Image img(o.rows, o.cols, channel_names(o));
  if (m.precision() == Precision::f32) {
    m.device().queue().enqueue_read_buffer(b, 0, img.data.size() * 4, img.data.data());
  } else {
    std::vector<double> d(img.data.size());
    m.device().queue().enqueue_read_buffer(b, 0, d.size() * 8, d.data());
    std::copy(d.begin(), d.end(), img.data.begin());
  }
  return img;
}
}  // namespace

void write_phase_exr(const std::string& path, const Optics& optics, const std::vector<float>& phase,
                     const std::vector<double>& scale, const RunFacts& facts) {
  Image img(optics.rows, optics.cols, channel_names(optics));
  if (phase.size() != img.data.size()) throw Error(path, "phase size does not match the optics");
  img.data = phase;
  ExrAttributes a;
  a.strings["holocl.optics"] = optics.to_json();
  a.strings["holocl.method"] = facts.method;
  a.strings["holocl.scene"] = facts.scene;
  a.float_vectors["holocl.scale"] = std::vector<float>(scale.begin(), scale.end());
  write_exr(path, img, a);
}

PhaseFile read_phase_exr(const std::string& path, const Optics* optics) {
  ExrAttributes a;
  Image img = read_exr(path, &a);
  PhaseFile f;
  if (optics)
    f.optics = *optics;
  else if (a.strings.count("holocl.optics"))
    f.optics = Optics::from_json(a.strings.at("holocl.optics"), path + " (holocl.optics)");
  if (img.rows != f.optics.rows || img.cols != f.optics.cols)
    throw Error(path, "is " + std::to_string(img.rows) + "×" + std::to_string(img.cols) + " but the optics' SLM is " +
                          std::to_string(f.optics.rows) + "×" + std::to_string(f.optics.cols));
  if (img.channels != channel_names(f.optics)) {
    std::string got, want;
    for (auto& c : img.channels) got += c + " ";
    for (auto& c : channel_names(f.optics)) want += c + " ";
    throw Error(path, "has channels [ " + got + "] but the optics expect [ " + want + "]");
  }
  f.phase = std::move(img.data);
  f.scale.assign(f.optics.channels(), 1.0);
  if (auto it = a.float_vectors.find("holocl.scale"); it != a.float_vectors.end()) {
    if (it->second.size() != f.optics.channels())
      throw Error(path, "holocl.scale has " + std::to_string(it->second.size()) + " entries, expected one per channel");
    for (std::size_t c = 0; c < f.scale.size(); ++c) {
      if (!std::isfinite(it->second[c])) throw Error(path, "holocl.scale has a non-finite entry");
      f.scale[c] = it->second[c];
    }
  }
  return f;
}

void write_slm_pngs(const std::string& dir, const Optics& optics, const std::vector<float>& phase) {
  const std::size_t N = optics.rows * optics.cols;
  for (std::size_t c = 0; c < optics.channels(); ++c) {
    std::vector<std::uint8_t> px(N);
    const double range = optics.phase_range_pi[c] * M_PI;
    for (std::size_t i = 0; i < N; ++i) {
      double p = std::fmod(double(phase[c * N + i]), 2 * M_PI);
      if (p < 0) p += 2 * M_PI;
      px[i] = std::uint8_t(std::lround(std::min(255.0, 255.0 * p / range)));
    }
    write_png(dir + "/slm_" + optics.channel_name(c) + ".png", px, optics.rows, optics.cols, 1);
  }
}

void write_convergence(const std::string& dir, const std::vector<IterationRecord>& history) {
  std::ostringstream csv;
  csv << "iteration,wall_s,loss,probe_psnr\n";
  csv.precision(9);
  Series loss{"loss", {}, {}}, psnr{"probe PSNR (dB)", {}, {}};
  for (const auto& r : history) {
    csv << r.iteration << "," << r.wall_s << "," << r.loss << ",";
    if (std::isfinite(r.probe_psnr)) {
      csv << r.probe_psnr;
      psnr.x.push_back(r.wall_s);
      psnr.y.push_back(r.probe_psnr);
    }
    csv << "\n";
    if (r.loss > 0 && std::isfinite(r.loss)) {
      loss.x.push_back(r.wall_s);
      loss.y.push_back(r.loss);
    }
  }
  write_text(dir + "/convergence.csv", csv.str());
  if (loss.x.size() >= 2) {
    LinePlot plot;
    plot.title = "convergence";
    plot.x_label = "wall time (s)";
    plot.left_label = "loss";
    plot.right_label = "probe PSNR (dB)";
    plot.left = {loss};
    if (psnr.x.size() >= 2) plot.right = {psnr};
    plot.log_left = true;
    write_line_plot(dir + "/convergence.png", plot);
  }
}

std::string metrics_json(const RunFacts& f, const std::vector<double>& scale, const EvalResult& eval,
                         const EvalSettings& settings) {
  nlohmann::ordered_json j;
  j["method"] = f.method;
  j["scene"] = f.scene;
  j["iterations"] = f.iterations;
  j["wall_s"] = f.wall_s;
  j["device"] = f.device;
  j["stop_reason"] = f.stop_reason;
  j["pupils_per_iteration"] = f.pupils;
  j["seed"] = f.seed;
  j["precision"] = f.precision;
  j["fft_backend"] = f.fft_backend;
  j["focus_range_mm"] = {f.z_min_mm, f.z_max_mm};
  if (f.device_memory_bytes) j["device_memory_bytes"] = f.device_memory_bytes;
  j["scale"] = scale;
  const nlohmann::json e = nlohmann::json::parse(eval_json(eval, settings));
  j["families"] = e.at("families");
  if (e.contains("settings")) j["evaluation"] = e.at("settings");
  return j.dump(2) + "\n";
}

void write_metrics_json(const std::string& path, const RunFacts& facts, const std::vector<double>& scale,
                        const EvalResult& eval, const EvalSettings& settings) {
  write_text(path, metrics_json(facts, scale, eval, settings));
}

void write_views_png(const std::string& path, CoherentModel& model, const bc::buffer& phase,
                     const std::vector<double>& scale, TargetSource& targets, const EvalResult& eval,
                     std::size_t per_family) {
  bc::buffer img = model.make_image(), tgt = model.make_image();
  model.set_phase(phase);
  std::vector<std::vector<Tile>> rows;
  std::map<Family, std::size_t> shown;
  for (const PupilResult& r : eval.pupils) {
    if (shown[r.family]++ >= per_family) continue;
    model.view(r.pupil, img);
    targets.refocus(r.pupil, tgt);
    Image sim = download_image(model, img), t = download_image(model, tgt);
    const std::size_t N = sim.pixels();
    for (std::size_t c = 0; c < sim.channels.size(); ++c)
      for (std::size_t i = 0; i < N; ++i) sim.data[c * N + i] = float(scale[c] * sim.data[c * N + i]);
    double peak = 0;
    for (float v : t.data) peak = std::max(peak, double(v));
    std::ostringstream label;
    label.precision(3);
    label << to_string(r.family) << " x" << r.pupil.x << " y" << r.pupil.y << " z" << r.pupil.z << " d" << r.pupil.d;
    std::ostringstream l2;
    l2.precision(3);
    l2 << "simulated " << std::fixed << r.psnr << " dB";
    rows.push_back({Tile{t, "target " + label.str(), peak}, Tile{sim, l2.str(), peak}});
  }
  write_tile_grid(path, rows);
}

}  // namespace holocl
