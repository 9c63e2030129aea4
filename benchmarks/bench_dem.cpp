// DEM throughput on the peers' benchmark scenes (../shared/bench/peers/README.md): "settle" (a loose start
// falling onto a floor) and "dense" (the settled bed), in a periodic 2 mm x 1 mm box with a floor at z = 0,
// dt = 5e-7 s, skin 8.1 um; "base" (no adhesion) and "coh" (adhesion, gamma = 1e-4 J/m^2 as the peers' DMT).
// The very particles of the peers' CSV files are loaded. Prints one CSV row per run with particle-steps/s
// and the per-kernel breakdown.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "benchmarks/pair_passes.hpp"
#include "runtime/engine/memory_policy.hpp"
#include "runtime/engine/system.hpp"

using namespace spreadsim;

namespace {

ParticleStore load_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::getline(in, line);  // header: id,diameter_m,density_kg_m3,x_m,y_m,z_m
  ParticleStore p;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string cell;
    double v[6];
    for (double& x : v) {
      std::getline(ls, cell, ',');
      x = std::stod(cell);
    }
    ParticleInit q;
    q.id = static_cast<std::uint64_t>(v[0]);
    q.radius = 0.5 * v[1];
    q.density = v[2];
    q.position = {v[3], v[4], v[5]};
    add_particle(p, q);
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  spreadsim::use_fixed_mmap_threshold();  // as the CLI does
  CLI::App app{"spreadsim DEM benchmark on the peers' settle and dense scenes"};
  std::string data_dir = "../shared/bench/peers/data";
  std::string scene = "dense", law = "base";
  int n = 42000, threads = 1;
  long steps = 0;
  bool header = true;
  int rebuild_every = 0;
  bool adhesion_code = false;
  app.add_option("--data", data_dir, "folder with init_<N>.csv and dense_<N>.csv");
  app.add_option("--scene", scene, "settle | dense")->check(CLI::IsMember({"settle", "dense"}));
  app.add_option("--law", law, "base | coh")->check(CLI::IsMember({"base", "coh"}));
  app.add_option("-n", n, "particle count (20000 or 42000)");
  app.add_option("--threads", threads, "threads");
  app.add_option("--steps", steps, "steps (default: 20000 settle, 10000 dense, as the peers)");
  app.add_flag("!--no-header", header, "omit the CSV header");
  app.add_option("--rebuild-every", rebuild_every, "force a neighbour rebuild every N steps (rebuild cost)");
  app.add_flag(
      "--with-adhesion-code", adhesion_code,
      "base law run through the kernels compiled with the adhesion term (what specialisation saves)");
  bool scalar_pairs = false;
  app.add_flag("--scalar-pairs", scalar_pairs,
               "the scalar pair loop instead of the SIMD lanes (the same trajectory; the lanes' gain): the "
               "model gets a second material with the same parameters, which the lanes do not hold");
  int pair_pass_rounds = 0;
  double clock_ghz = 0.0;
  app.add_option(
      "--pair-passes", pair_pass_rounds,
      "after the steps: R rounds of the pair loop stopped after each pass, and the gather (stderr)");
  app.add_option("--clock-ghz", clock_ghz,
                 "with --pair-passes: the clock for cycles (default: /proc/cpuinfo)");
  CLI11_PARSE(app, argc, argv);
  if (steps <= 0) steps = scene == "settle" ? 20000 : 10000;
  const std::string file =
      data_dir + "/" + (scene == "settle" ? "init_" : "dense_") + std::to_string(n) + ".csv";

  const bool coh = law == "coh";
  const double gamma = coh ? 1e-4 : 0.0;
  const double g_cut = 0.135e-6;
  const ContactParams prm = make_contact_params({.stiffness_n_per_m = 0.34,
                                                 .poisson_ratio = 0.342,
                                                 .restitution = 0.4,
                                                 .friction = 0.4,
                                                 .rolling_friction = 0.07,
                                                 .surface_energy_j_m2 = gamma,
                                                 .hamaker_j = 40e-20,
                                                 .adhesion_cutoff_gap_m = g_cut,
                                                 .tension_cutoff = true});
  SystemModel model;
  model.dt_s = 5e-7;
  model.gravity = {0, 0, -9.81};
  model.skin_m = 8.1e-6;
  model.box.periodic = {true, true, false};
  model.box.length = {2e-3, 1e-3, 0};
  model.pair_params = single_material_table(prm);
  if (scalar_pairs) {  // two materials, every particle of the first: the same law through the scalar loop
    model.material_count = 2;
    model.pair_params.assign(4, prm);
  }
  model.features = {true, true, coh || adhesion_code};
  model.adhesion_reach_m = coh ? g_cut : 0.0;
  if (adhesion_code) law += "+adhesion-code";
  WallBody floor;
  floor.name = "floor";
  floor.plane_z = 0.0;
  floor.params.assign(static_cast<std::size_t>(model.material_count), prm);
  floor.adhesive = coh;

  Device dev(threads);
  System sys(dev, model, load_csv(file), {floor});
  const auto t0 = std::chrono::steady_clock::now();
  for (long s = 0; s < steps; ++s) {
    if (rebuild_every > 0 && s % rebuild_every == 0) sys.invalidate_neighbors();
    sys.step();
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double ps = static_cast<double>(sys.particles().size()) * static_cast<double>(steps) / wall;
  const KernelTimers& t = sys.timers();
  if (header)
    std::printf(
        "scene,law,N,threads,steps,wall_s,particle_steps_per_s,per_core,pairs,contacts,rebuilds,"
        "t_integrate,t_binning,t_sort_reorder,t_neighbor_build,t_history_merge,t_pair_forces,"
        "t_wall_gather_kick\n");
  if (rebuild_every > 0) law += "-rebuild" + std::to_string(rebuild_every);
  if (!sys.pair_lanes()) law += "-scalar";
  std::printf("%s,%s,%d,%d,%ld,%.3f,%.4g,%.4g,%zu,%zu,%llu,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n",
              scene.c_str(), law.c_str(), n, threads, steps, wall, ps, ps / threads, sys.pair_count(),
              sys.contact_count(), static_cast<unsigned long long>(sys.rebuilds()), t.integrate, t.binning,
              t.sort_reorder, t.neighbor_build, t.history_merge, t.pair_forces, t.wall_forces_gather);
  if (pair_pass_rounds > 0) print_pair_passes(sys, threads, pair_pass_rounds, clock_ghz, stderr);
  return 0;
}
