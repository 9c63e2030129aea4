// Packing-fraction field: error of the voxel method against the exact method, and run time, on a settled bed.
// For voxel 10, 5, 2.5, 1.25 um and the exact method, at 1 and 2 threads: |mean Phi - exact|, |std Phi -
// exact|, |H - exact| and the best of 3 run times. Prints a markdown table; --csv writes the same rows as
// CSV.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/analysis/packing.hpp"

namespace {

struct Bed {
  std::vector<double> x, y, z, r;
};

// Header `id,diameter_m,density_kg_m3,x_m,y_m,z_m`.
Bed read_bed(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::getline(in, line);
  Bed b;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string f[6];
    for (auto& s : f) std::getline(ss, s, ',');
    b.r.push_back(0.5 * std::stod(f[1]));
    b.x.push_back(std::stod(f[3]));
    b.y.push_back(std::stod(f[4]));
    b.z.push_back(std::stod(f[5]));
  }
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_packing: voxel vs exact packing-fraction field"};
  std::string bed_path = "/work/shared/bench/peers/data/dense_42000.csv", csv_path;
  double length = 2e-3, width = 1e-3, period = 2e-3;
  int repeats = 3;
  app.add_option("particles", bed_path, "particles CSV (id,diameter_m,density_kg_m3,x_m,y_m,z_m)");
  app.add_option("--csv", csv_path, "write the rows as CSV here");
  app.add_option("--length", length, "window length in x from 0 [m]");
  app.add_option("--width", width, "periodic width in y [m]");
  app.add_option("--period-x", period, "periodic length in x [m]");
  app.add_option("--repeats", repeats, "timed runs per case (best is reported)");
  CLI11_PARSE(app, argc, argv);

  const Bed bed = read_bed(bed_path);
  spreadsim::PackingOptions base;
  base.window_x0_m = 0.0;
  base.window_length_m = length;
  base.y0_m = 0.0;
  base.width_y_m = width;
  base.period_x_m = period;

  struct Row {
    std::string method;
    double voxel_um;
    int threads;
    double time_s, phi_mean, phi_std, h_mean, err_mean, err_std, err_h;
  };
  std::vector<Row> rows;
  const double voxels_um[] = {10.0, 5.0, 2.5, 1.25};
  for (int threads : {1, 2}) {
    spreadsim::Device dev(threads);
    auto time_case = [&](const spreadsim::PackingOptions& o, spreadsim::PackingField& out) {
      double best = INFINITY;
      for (int k = 0; k < repeats; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        out = spreadsim::evaluate_packing(dev, bed.x, bed.y, bed.z, bed.r, o);
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      return best;
    };
    spreadsim::PackingOptions oe = base;
    oe.method = spreadsim::PackingOptions::Method::Exact;
    spreadsim::PackingField exact;
    const double te = time_case(oe, exact);
    rows.push_back({"exact", 0.0, threads, te, exact.packing_fraction_mean, exact.packing_fraction_std,
                    exact.mean_layer_height_m, 0, 0, 0});
    for (double dv : voxels_um) {
      spreadsim::PackingOptions ov = base;
      ov.voxel_size_m = dv * 1e-6;
      spreadsim::PackingField f;
      const double t = time_case(ov, f);
      rows.push_back({"voxel", dv, threads, t, f.packing_fraction_mean, f.packing_fraction_std,
                      f.mean_layer_height_m, std::abs(f.packing_fraction_mean - exact.packing_fraction_mean),
                      std::abs(f.packing_fraction_std - exact.packing_fraction_std),
                      std::abs(f.mean_layer_height_m - exact.mean_layer_height_m)});
    }
  }

  std::printf("bed %s: %zu particles, window x [0, %.3g) mm, y [0, %.3g) mm, period_x %.3g mm\n\n",
              bed_path.c_str(), bed.x.size(), length * 1e3, width * 1e3, period * 1e3);
  std::printf(
      "| method | voxel [um] | threads | time [s] (best of %d) | mean Phi | std Phi | H [um] | "
      "abs err mean | abs err std | abs err H [um] |\n",
      repeats);
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows)
    std::printf("| %s | %s | %d | %.4f | %.6f | %.6f | %.3f | %.2e | %.2e | %.3f |\n", r.method.c_str(),
                r.method == "exact" ? "-" : std::to_string(r.voxel_um).substr(0, 4).c_str(), r.threads,
                r.time_s, r.phi_mean, r.phi_std, r.h_mean * 1e6, r.err_mean, r.err_std, r.err_h * 1e6);
  if (!csv_path.empty()) {
    std::ofstream out(csv_path);
    out << "method,voxel_um,threads,time_s,phi_mean,phi_std,h_mean_m,abs_err_mean,abs_err_std,abs_err_h_m\n";
    char buf[512];
    for (const Row& r : rows) {
      std::snprintf(buf, sizeof buf, "%s,%.4g,%d,%.6e,%.12g,%.12g,%.12g,%.6e,%.6e,%.6e\n", r.method.c_str(),
                    r.voxel_um, r.threads, r.time_s, r.phi_mean, r.phi_std, r.h_mean, r.err_mean, r.err_std,
                    r.err_h);
      out << buf;
    }
    std::printf("\nwrote %s\n", csv_path.c_str());
  }
  return 0;
}
