// shark dataset colour: CNN training data from what the LiDAR pipeline
// detects on random generated tracks (scenarios/dataset.h).
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "autonomy/perception/lidar/colour_net.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "scenarios/dataset.h"

namespace shark::cli {

namespace {

const char* kHelp =
    "usage: shark dataset colour --tracks N --out DIR [options]\n"
    "Samples for the colour CNN from random generated tracks: the car drives one lap of\n"
    "each on ground-truth cones + pure pursuit, the simulated LiDAR is stepped with the\n"
    "physics and every taken scan goes through the LiDAR cone detector. A sample is the\n"
    "detected cones in front of the car within the max range, nearest first, at most 15,\n"
    "labelled by the nearest true cone within 0.5 m (left 1, right 2; orange cones and\n"
    "unmatched false positives by their side of the centerline). Same args, same bytes.\n"
    "Writes DIR/colour.bin and DIR/README.txt.\n"
    "  --tracks N             generated tracks (required), seeds S .. S+N-1\n"
    "  --out DIR              output directory (required)\n"
    "  --seed S               first track seed (default 1)\n"
    "  --scheme fsac|fsg      cone colours (default fsac)\n"
    "  --samples-per-track K  at most K samples per track (default 0: the whole lap)\n"
    "  --scan-every k         take every k-th LiDAR revolution (default 1)\n"
    "  --max-range R          cones up to R m from the car (default 20)\n"
    "  --lidar vlp16|hdl32|os64  sensor preset (default vlp16)\n"
    "  --width A:B            each track's width from A..B m (default 3:5; A alone fixes it)\n"
    "  --cone-spacing A:B     each track's cone spacing from A..B m (default 3:5)\n"
    "  --jobs N               worker processes, each taking every N-th track (default: all\n"
    "                         cores; the same colour.bin bytes for any N; 1: this process)\n";

}  // namespace

int cmd_dataset(int argc, char** argv) {
  if (argc < 1 || std::string(argv[0]) == "--help" || std::string(argv[0]) == "-h") {
    std::printf("%s", kHelp);
    return argc < 1 ? 2 : 0;
  }
  if (std::string(argv[0]) == "camera") return cmd_dataset_camera(argc - 1, argv + 1);
  try {
    if (std::string(argv[0]) != "colour")
      throw std::runtime_error("dataset: unknown kind '" + std::string(argv[0]) +
                               "' (colour or camera; see shark dataset --help)");
    scenarios::ColourDatasetConfig cfg;
    cfg.jobs = default_jobs();
    long long tracks = -1, seed = 1, spt = 0, every = 1;
    std::string out;
    for (ArgWalker a(argc - 1, argv + 1, "dataset colour"); a.next();) {
      const std::string& k = a.arg();
      if (a.is_help()) {
        std::printf("%s", kHelp);
        return 0;
      }
      if (!a.is_option()) throw std::runtime_error("dataset colour: unexpected '" + k + "'");
      if (k == "--tracks") {
        tracks = to_int(k, a.value());
      } else if (k == "--out") {
        out = a.value();
      } else if (k == "--seed") {
        seed = to_int(k, a.value());
      } else if (k == "--scheme") {
        const std::string v = a.value();
        if (v == "fsac")
          cfg.scheme = tracks::ColorScheme::FSAC;
        else if (v == "fsg")
          cfg.scheme = tracks::ColorScheme::FSG;
        else
          throw std::runtime_error("--scheme must be fsac or fsg, got '" + v + "'");
      } else if (k == "--samples-per-track") {
        spt = to_int(k, a.value());
      } else if (k == "--scan-every") {
        every = to_int(k, a.value());
      } else if (k == "--max-range") {
        cfg.max_range_m = to_double(k, a.value());
      } else if (k == "--lidar") {
        cfg.drive.lidar_preset = a.value();
      } else if (k == "--width") {
        to_range(k, a.value(), cfg.width_min_m, cfg.width_max_m);
      } else if (k == "--cone-spacing") {
        to_range(k, a.value(), cfg.spacing_min_m, cfg.spacing_max_m);
      } else if (k == "--jobs") {
        cfg.jobs = job_count(k, a.value());
      } else {
        a.unknown();
      }
    }
    if (tracks < 1) throw std::runtime_error("dataset colour: --tracks N (N >= 1) is required");
    if (out.empty()) throw std::runtime_error("dataset colour: --out DIR is required");
    if (seed < 0) throw std::runtime_error("dataset colour: --seed must be >= 0");
    if (spt < 0) throw std::runtime_error("dataset colour: --samples-per-track must be >= 0");
    if (every < 1) throw std::runtime_error("dataset colour: --scan-every must be >= 1");
    if (!(cfg.max_range_m > 0.0))
      throw std::runtime_error("dataset colour: --max-range must be > 0");
    sim::lidar_preset(cfg.drive.lidar_preset);  // throws on an unknown name
    cfg.tracks = static_cast<int>(tracks);
    cfg.seed = static_cast<std::uint64_t>(seed);
    cfg.samples_per_track = static_cast<int>(spt);
    cfg.drive.scan_every = static_cast<int>(every);

    const bool tty = isatty(STDERR_FILENO) != 0;
    scenarios::ColourDatasetStats st;
    const auto samples = scenarios::generate_colour_dataset(
        cfg,
        [&](int done, int n, std::size_t count) {
          if (tty) std::fprintf(stderr, "\rtrack %d/%d, %zu samples", done, n, count);
        },
        &st);
    if (tty) std::fprintf(stderr, "\n");
    std::filesystem::create_directories(out);
    const std::string bin = (std::filesystem::path(out) / "colour.bin").string();
    autonomy::write_colour_dataset(bin, samples);

    std::string cmd = "shark dataset";
    for (int i = 0; i < argc; ++i) cmd += std::string(" ") + argv[i];
    const double rate = st.wall_s > 0.0 ? static_cast<double>(st.samples) / st.wall_s : 0.0;
    const double lf = st.cones ? 100.0 * static_cast<double>(st.left) / st.cones : 0.0;
    std::ofstream readme(std::filesystem::path(out) / "README.txt");
    if (!readme) throw std::runtime_error("dataset colour: cannot write README.txt in " + out);
    readme << "shark colour dataset\n\n"
           << "Command: " << cmd << "\n"
           << "Tracks: " << cfg.tracks << " generated (seeds " << cfg.seed << " .. "
           << cfg.seed + static_cast<std::uint64_t>(cfg.tracks) - 1 << ", scheme "
           << tracks::to_string(cfg.scheme) << "), LiDAR " << cfg.drive.lidar_preset << ", every "
           << cfg.drive.scan_every << ". revolution, max range " << cfg.max_range_m << " m\n"
           << "Layout per track (uniform from its seed): width " << cfg.width_min_m << " .. "
           << cfg.width_max_m << " m, cone spacing " << cfg.spacing_min_m << " .. "
           << cfg.spacing_max_m << " m\n"
           << "Samples: " << st.samples << " (" << st.cones << " cones: " << st.left
           << " left/label 1, " << st.right << " right/label 2, " << st.unmatched
           << " unmatched false positives labelled by their side of the centerline)\n"
           << "Scans with no cone in front (no sample): " << st.empty_scans << "\n\n"
           << "Format of colour.bin: the text line \"shark-colour-dataset v1 <count>\\n\",\n"
           << "then <count> records, each 30 float32 (x0 y0 x1 y1 .. x14 y14: cones in the car's\n"
           << "body frame at the scan's stamp, x forward, y left, metres, nearest first,\n"
           << "zero-padded), 15 uint8 labels (0 padding, 1 left boundary, 2 right boundary),\n"
           << "15 float32 ranges (distance of each slot's cone from the car's CoG, m; 0 for\n"
           << "padding), all little-endian. Read with autonomy::read_colour_dataset.\n"
           << "Labels: the role of the nearest true cone within 0.5 m; orange cones and\n"
           << "unmatched detections by the side of the centerline they stand on.\n";
    std::printf("%s: %zu samples from %d tracks (%zu cones, left %.1f %%, right %.1f %%)\n",
                bin.c_str(), st.samples, cfg.tracks, st.cones, lf, st.cones ? 100.0 - lf : 0.0);
    if (cfg.jobs > 1)
      std::printf("%.0f samples/s (%.2f s, %d jobs)\n", rate, st.wall_s,
                  std::min(cfg.jobs, cfg.tracks));
    else
      std::printf("%.0f samples/s (%.2f s)\n", rate, st.wall_s);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark dataset: %s\n", e.what());
    return 2;
  }
}

}  // namespace shark::cli
