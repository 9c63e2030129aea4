// A scene's per-kernel breakdown over N steps, the way the runner steps it (stages, tool-force sampling).
//   bench_scene SCENE --make-checkpoint CK.h5 [--spread-steps K]   run until the spread starts (+ K steps),
//   save bench_scene SCENE --checkpoint CK.h5 --steps N --threads T     N steps from that checkpoint, the
//   breakdown bench_scene SCENE --steps N --threads T                        N steps from the scene's start
// --freeze on|off with --checkpoint: the run from the checkpoint with the freeze switched (the checkpoint's
// scene is otherwise kept; from_checkpoint alone keeps the freeze its run had). Refused where particles are
// asleep, so it is for checkpoints made with numerics.freeze=false or before the freeze's stages.
// Prints the wall time, particle-steps/s, neighbour rebuilds and the steps per rebuild in the window, the
// System's coarse timers and the device's per-label launch times (benchmarks/headline_breakdown.sh).
// --pair-passes R: then the cost of each pass of the pair loop at the window's end, by difference (the loop
// stopped after the row walk, the packing, the law, and in full; R rounds, the four in turn in each, the
// state left as it was), and of the gather of the pair forces: ns and cycles (at --clock-ghz, default the
// first "cpu MHz" of /proc/cpuinfo) per listed pair, per pair in range and per contact.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>

#include "benchmarks/pair_passes.hpp"
#include "runtime/engine/memory_policy.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/run/simulation.hpp"
#include "runtime/scene/scene_parser.hpp"

using namespace spreadsim;

int main(int argc, char** argv) {
  spreadsim::use_fixed_mmap_threshold();  // as the CLI does
  CLI::App app{"per-kernel breakdown of a scene over N steps (from its start or from a checkpoint)"};
  std::string scene, checkpoint, make_checkpoint;
  std::vector<std::string> sets;
  long steps = 1000, spread_steps = 0;
  int threads = 1;
  app.add_option("scene", scene, "scene file (TOML)")->required();
  app.add_option("--set", sets, "override KEY=VALUE (repeatable)");
  app.add_option("--threads", threads, "threads");
  app.add_option("--steps", steps, "steps to measure");
  app.add_option("--checkpoint", checkpoint, "start from this checkpoint (written by --make-checkpoint)");
  app.add_option(
      "--make-checkpoint", make_checkpoint,
      "run the scene until its spread stage starts, then --spread-steps more, and write a checkpoint");
  app.add_option("--spread-steps", spread_steps, "with --make-checkpoint: steps into the spread");
  long max_make_steps = 0;
  app.add_option("--max-steps", max_make_steps,
                 "with --make-checkpoint: a step budget (0: none); the checkpoint is written where it ends");
  std::string pair_precision;
  app.add_option("--pair-precision", pair_precision,
                 "the pair lanes' precision, double or mixed (default: the scene's numerics.pair_precision; "
                 "switches a checkpoint's run too)")
      ->check(CLI::IsMember({"double", "mixed"}));
  int reorder_every = -1;
  app.add_option(
      "--reorder-every", reorder_every,
      "reorder into cell order every K rebuilds (0: never; default: the scene's numerics.reorder_every)");
  std::string skin_mode;
  double skin_target_steps = 50.0, skin_max_um = 0.0;
  CLI::Option* skin_mode_opt =
      app.add_option("--skin-mode", skin_mode,
                     "neighbour skins: uniform or per_particle (default: the scene's numerics.skin_mode)")
          ->check(CLI::IsMember({"uniform", "per_particle"}));
  // (without --skin-mode they would be ignored: refused instead)
  app.add_option("--skin-target-steps", skin_target_steps, "with --skin-mode per_particle: target steps")
      ->needs(skin_mode_opt);
  app.add_option("--skin-max-um", skin_max_um,
                 "with --skin-mode per_particle: largest skin, um (0: 4 x skin)")
      ->needs(skin_mode_opt);
  std::string freeze;
  app.add_option(
         "--freeze", freeze,
         "with --checkpoint: switch numerics.freeze for the run from it (checkpoints with no sleepers)")
      ->check(CLI::IsMember({"on", "off"}));
  int pair_pass_rounds = 0;
  app.add_option(
      "--pair-passes", pair_pass_rounds,
      "after the window: R rounds of the pair loop stopped after each pass (walk, pack, law, full) "
      "and of the gather: each pass's cost per listed pair");
  double clock_ghz = 0.0;
  app.add_option("--clock-ghz", clock_ghz,
                 "with --pair-passes: the clock for cycles (default: /proc/cpuinfo)");
  CLI11_PARSE(app, argc, argv);
  if (!sets.empty() && !checkpoint.empty()) {
    // (a checkpoint carries its scene: an override would be ignored, so it is refused)
    std::fprintf(stderr,
                 "error: --set with --checkpoint: the scene comes from the checkpoint (make the "
                 "checkpoint with the override; --freeze switches the freeze)\n");
    return 2;
  }
  if (!freeze.empty() && checkpoint.empty()) {
    std::fprintf(stderr,
                 "error: --freeze needs --checkpoint (from a scene, use --set numerics.freeze=...)\n");
    return 2;
  }

  using Clock = std::chrono::steady_clock;
  if (!make_checkpoint.empty()) {
    Simulation sim(parse_scene_file(scene, sets), threads);
    const auto t0 = Clock::now();
    auto budget_left = [&] {
      return max_make_steps <= 0 || sim.system().steps_done() < static_cast<std::uint64_t>(max_make_steps);
    };
    while (!sim.done() && sim.stage() != Stage::Spread && budget_left()) sim.advance_steps(100);
    if (sim.stage() == Stage::Spread)
      for (long k = 0; k < spread_steps && budget_left() && !sim.done(); k += 100)
        sim.advance_steps(static_cast<std::uint64_t>(std::min<long>(100, spread_steps - k)));
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    sim.write_checkpoint(make_checkpoint);
    std::printf("checkpoint %s: stage %s, step %llu, t = %.6g s, %zu particles (%.1f s to make)\n",
                make_checkpoint.c_str(), stage_name(sim.stage()),
                static_cast<unsigned long long>(sim.system().steps_done()), sim.system().time_s(),
                sim.system().particles().size(), wall);
    return 0;
  }
  std::unique_ptr<Simulation> sim;
  if (checkpoint.empty()) {
    sim = std::make_unique<Simulation>(parse_scene_file(scene, sets), threads);
  } else if (freeze.empty()) {
    sim = Simulation::from_checkpoint(checkpoint, threads);
  } else {
    // The checkpoint's scene as from_checkpoint rebuilds it, with the freeze switched in the spec and the
    // state.
    try {
      SimulationState s = read_checkpoint_file(checkpoint);
      for (std::uint8_t a : s.particles.asleep)
        if (a != 0) {
          std::fprintf(stderr,
                       "error: --freeze: checkpoint %s has sleeping particles (make it with "
                       "numerics.freeze=false)\n",
                       checkpoint.c_str());
          return 2;
        }
      std::string text;
      std::vector<std::string> overrides;
      split_scene_source(s.scene_text, &text, &overrides);
      SceneSpec spec = parse_scene_string(text, s.scene_source, overrides);
      spec.numerics.freeze = s.freeze = freeze == "on";
      sim = std::make_unique<Simulation>(std::move(spec), threads);
      sim->import_state(std::move(s));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 2;
    }
  }
  const System& sys = sim->system();
  // The System is the benchmark's own (non-const) object; Simulation only hands it out const.
  if (reorder_every >= 0) const_cast<System&>(sys).set_reorder_every(reorder_every);
  if (!pair_precision.empty()) const_cast<System&>(sys).set_pair_precision(pair_precision == "mixed");
  if (!skin_mode.empty()) {
    const double skin_m = sys.model().skin_m;
    const_cast<System&>(sys).set_skins(skin_mode == "per_particle", skin_target_steps,
                                       skin_max_um > 0.0 ? skin_max_um * 1e-6 : 4.0 * skin_m);
  }
  const KernelTimers t0 = sys.timers();
  const std::uint64_t rebuilds0 = sys.rebuilds(), steps0 = sys.steps_done();
  sys.device().reset_kernel_times();
  const auto c0 = Clock::now();
  sim->advance_steps(static_cast<std::uint64_t>(steps));
  const double wall = std::chrono::duration<double>(Clock::now() - c0).count();
  const KernelTimers& t1 = sys.timers();
  const std::uint64_t done = sys.steps_done() - steps0, rebuilds = sys.rebuilds() - rebuilds0;
  const double n = static_cast<double>(sys.particles().size());
  std::printf("scene %s, %d thread(s), stage %s, freeze %s, %llu steps, %.0f particles, %zu pairs\n",
              sim->spec().name.c_str(), threads, stage_name(sim->stage()),
              sim->spec().numerics.freeze ? "on" : "off", static_cast<unsigned long long>(done), n,
              sys.pair_count());
  std::printf("wall %.3f s, %.4g particle-steps/s (%.4g per thread), %.1f us/step\n", wall,
              n * static_cast<double>(done) / wall, n * static_cast<double>(done) / wall / threads,
              1e6 * wall / std::max<double>(1.0, static_cast<double>(done)));
  std::printf("pair kernel: %s\n", sys.pair_lanes_mixed() ? "SIMD lanes, mixed precision"
                                   : sys.pair_lanes()     ? "SIMD lanes"
                                                          : "scalar");
  std::printf("rebuilds %llu, one every %.1f steps\n", static_cast<unsigned long long>(rebuilds),
              rebuilds ? static_cast<double>(done) / static_cast<double>(rebuilds) : 0.0);
  // The state after the window, to compare with another code's run of the same start (peers_spreading.sh):
  // kinetic energy, overlapping pairs, and each tool's last recorded load and position.
  std::printf("kinetic energy %.6g J, %zu contacts, %zu asleep\n", sys.kinetic_energy_j(),
              sys.contact_count(), sys.asleep_count());
  for (const ToolSeries& ts : sim->tool_series())
    if (!ts.time_s.empty() && std::any_of(sim->spec().tools.begin(), sim->spec().tools.end(),
                                          [&](const ToolSpec& t) { return t.name == ts.name; }))
      std::printf("tool %s at t = %.6g s: x = %.6g m, force on it (%.4g, %.4g, %.4g) N\n", ts.name.c_str(),
                  ts.time_s.back(), ts.position_m.back().x, ts.force_n.back().x, ts.force_n.back().y,
                  ts.force_n.back().z);
  // The state after the window: two builds that claim the same physics must print the same hash.
  std::printf("state hash %016llx\n", static_cast<unsigned long long>(sys.state_hash()));
  std::printf("%-34s %10s %7s\n", "stage (System timers)", "s", "share");
  const std::pair<const char*, double> parts[] = {
      {"integrate", t1.integrate - t0.integrate},
      {"binning", t1.binning - t0.binning},
      {"sort_reorder", t1.sort_reorder - t0.sort_reorder},
      {"neighbor_build", t1.neighbor_build - t0.neighbor_build},
      {"history_merge", t1.history_merge - t0.history_merge},
      {"pair_forces", t1.pair_forces - t0.pair_forces},
      {"wall_forces_gather", t1.wall_forces_gather - t0.wall_forces_gather},
      {"fem", t1.fem - t0.fem}};
  for (const auto& [name, s] : parts) std::printf("%-34s %10.3f %6.1f%%\n", name, s, 100.0 * s / wall);
  std::printf("%-34s %10s %7s %9s %10s\n", "kernel (device launch label)", "s", "share", "launches",
              "us/step");
  std::vector<KernelTime> kt = sys.device().kernel_times();
  std::sort(kt.begin(), kt.end(),
            [](const KernelTime& a, const KernelTime& b) { return a.seconds > b.seconds; });
  double sum = 0.0;
  for (const KernelTime& k : kt) {
    sum += k.seconds;
    std::printf("%-34s %10.3f %6.1f%% %9llu %10.2f\n", k.label.c_str(), k.seconds, 100.0 * k.seconds / wall,
                static_cast<unsigned long long>(k.launches),
                1e6 * k.seconds / std::max<double>(1.0, static_cast<double>(done)));
  }
  std::printf("%-34s %10.3f %6.1f%%\n", "(outside launches)", wall - sum, 100.0 * (wall - sum) / wall);
  if (pair_pass_rounds > 0)
    print_pair_passes(const_cast<System&>(sys), threads, pair_pass_rounds, clock_ghz, stdout);
  return 0;
}
