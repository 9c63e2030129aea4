/* spreadsim C API: run a powder-spreading scene from C (or any language with a C FFI).
 *
 * Conventions (every function):
 *  - Returns a spreadsim_status. SPREADSIM_OK is 0; every other value is an error and leaves the outputs and
 *    the simulation as they were (unless the function says otherwise).
 *  - On an error the message is available from spreadsim_last_error() (this thread) and, when the handle was
 *    valid, from spreadsim_sim_last_error(sim). A successful call clears this thread's message.
 *  - No C++ exception and no signal crosses this boundary; nothing here exits or aborts the process.
 *  - A NULL handle or a NULL required pointer gives SPREADSIM_ERR_NULL. A handle that was never issued or was
 *    destroyed gives SPREADSIM_ERR_INVALID_HANDLE: handles are opaque tokens (not addresses; the library
 * never dereferences them) and a destroyed handle is never issued again.
 *  - Units are SI (m, s, N, N m). Particle rows are in ascending particle id order.
 *  - Copy functions take the caller's buffer and its capacity in elements of the buffer's type; `needed`
 *    (optional, may be NULL) receives the number of elements required, also when the call fails with
 *    SPREADSIM_ERR_BUFFER_TOO_SMALL (then nothing is copied); (NULL, 0) is thus a size query. Strings are
 *    NUL-terminated; their capacity counts the NUL, and `needed` includes it.
 *  - Structs the library hands to callbacks (spreadsim_progress, spreadsim_status_event) may gain fields at
 *    their end in later versions; read them through the pointer given (do not keep copies of them).
 *  - The run protocol (walltime, checkpoints, status events) is the CLI's (runtime/run/run_protocol.hpp);
 *    signals are the caller's: a handler may set a flag that the progress callback returns.
 * Thread safety: one handle must be used by one thread at a time (calls on the same handle from two threads
 * at once are not allowed); different handles may be used from different threads in parallel. The library
 * keeps one process-wide, mutex-protected table of live handles (so a stale handle is detected) and nothing
 * else. Determinism: a scene gives bitwise identical results for any thread count and in parallel with other
 * handles.
 */
#ifndef SPREADSIM_H
#define SPREADSIM_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#if defined(SPREADSIM_C_BUILDING)
#define SPREADSIM_API __declspec(dllexport)
#else
#define SPREADSIM_API __declspec(dllimport)
#endif
#elif defined(__GNUC__) || defined(__clang__)
#define SPREADSIM_API __attribute__((visibility("default")))
#else
#define SPREADSIM_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Version of this header; spreadsim_version_number() gives the library's (compare them to detect a mismatch).
 */
#define SPREADSIM_VERSION_MAJOR 0
#define SPREADSIM_VERSION_MINOR 1
#define SPREADSIM_VERSION_PATCH 4
#define SPREADSIM_VERSION_STRING "0.1.4"
#define SPREADSIM_VERSION_NUMBER \
  (SPREADSIM_VERSION_MAJOR * 10000 + SPREADSIM_VERSION_MINOR * 100 + SPREADSIM_VERSION_PATCH)

typedef enum spreadsim_status {
  SPREADSIM_OK = 0,
  SPREADSIM_ERR_NULL = 1,           /* a NULL handle or a NULL required pointer */
  SPREADSIM_ERR_INVALID_HANDLE = 2, /* a handle never issued, or already destroyed */
  SPREADSIM_ERR_BAD_INPUT = 3,      /* scene or override error (message: FILE:LINE:COL: error: KEY: ...), bad
                                       argument value */
  SPREADSIM_ERR_NUMERICAL = 4,      /* a numerical guard fired during a step (NaN, excessive overlap) */
  SPREADSIM_ERR_BUFFER_TOO_SMALL = 5, /* the caller's buffer is shorter than `needed` */
  SPREADSIM_ERR_STATE = 6,            /* not allowed now (override after the first step, advance after a
                                         numerical failure) */
  SPREADSIM_ERR_INTERNAL = 7          /* anything else: out of memory, an I/O failure, or a library bug (the
                                         message then begins "internal error (a bug in spreadsim") */
} spreadsim_status;

/* Stages of the run, as reported in spreadsim_progress.stage and by spreadsim_get_stage. */
typedef enum spreadsim_stage {
  SPREADSIM_STAGE_FILL = 0,
  SPREADSIM_STAGE_SETTLE = 1,
  SPREADSIM_STAGE_PISTON = 2,
  SPREADSIM_STAGE_SPREAD = 3,
  SPREADSIM_STAGE_FINAL_SETTLE = 4,
  SPREADSIM_STAGE_FIXED_STEPS = 5,
  SPREADSIM_STAGE_DONE = 6
} spreadsim_stage;

/* The opaque simulation handle. */
typedef struct spreadsim_sim spreadsim_sim;

/* ---- Version and errors
 * ------------------------------------------------------------------------------------ */

/* The library's version string ("0.1.4"); static storage, never freed. Thread-safe. */
SPREADSIM_API const char* spreadsim_version(void);
/* The library's version as MAJOR * 10000 + MINOR * 100 + PATCH (compare with SPREADSIM_VERSION_NUMBER). */
SPREADSIM_API int spreadsim_version_number(void);
/* Short constant name of a status ("SPREADSIM_ERR_NULL"); static storage. */
SPREADSIM_API const char* spreadsim_status_name(spreadsim_status status);
/* This thread's message of its last failed call, or "" when its last call succeeded. Owned by the library,
 * valid until this thread's next spreadsim call. Never NULL. */
SPREADSIM_API const char* spreadsim_last_error(void);
/* The message of the last failed call on `sim` ("" if none failed since its last successful call). Owned by
 * the handle, valid until the next call on it. For a NULL or invalid handle: a constant text saying so. Never
 * NULL. */
SPREADSIM_API const char* spreadsim_sim_last_error(const spreadsim_sim* sim);

/* ---- Life cycle
 * --------------------------------------------------------------------------------------------- */

/* Parses the scene (TOML, layout in scenes/README.md) with `override_count` overrides "KEY.PATH=VALUE" (the
 * CLI's --set syntax; `overrides` may be NULL when the count is 0) and builds the model with `threads` worker
 * threads (0: all cores). On success *out receives a new handle, owned by the caller (free it with
 * spreadsim_destroy); on failure *out is set to NULL. The scene text is kept, so that later overrides
 * re-parse it. Scene errors give SPREADSIM_ERR_BAD_INPUT; the overlap guard firing on the initial state
 * (particles placed into each other) gives SPREADSIM_ERR_NUMERICAL. */
SPREADSIM_API spreadsim_status spreadsim_create_from_file(const char* path, const char* const* overrides,
                                                          size_t override_count, int threads,
                                                          spreadsim_sim** out);
/* As spreadsim_create_from_file, from scene text; `source_name` names it in messages (NULL: "<string>"). */
SPREADSIM_API spreadsim_status spreadsim_create_from_string(const char* scene_text, const char* source_name,
                                                            const char* const* overrides,
                                                            size_t override_count, int threads,
                                                            spreadsim_sim** out);
/* Destroys the handle and everything it owns. The handle is invalid afterwards (a second destroy gives
 * SPREADSIM_ERR_INVALID_HANDLE). Must not run while another thread uses the same handle. */
SPREADSIM_API spreadsim_status spreadsim_destroy(spreadsim_sim* sim);

/* ---- Configuration (before the first step)
 * ------------------------------------------------------------------ */

/* Appends the override "KEY.PATH=VALUE" and re-parses the scene with all accumulated overrides, then rebuilds
 * the model. Only before the first step (else SPREADSIM_ERR_STATE). A bad override gives
 * SPREADSIM_ERR_BAD_INPUT and is not kept: the handle stays as it was. */
SPREADSIM_API spreadsim_status spreadsim_set_override(spreadsim_sim* sim, const char* key_equals_value);
/* (set_override and set_threads rebuild the model, so they can also fail as spreadsim_create_* does.) */
/* Sets the worker thread count (0: all cores; < 0 is SPREADSIM_ERR_BAD_INPUT) and rebuilds the model. Only
 * before the first step (else SPREADSIM_ERR_STATE). Results do not depend on it. */
SPREADSIM_API spreadsim_status spreadsim_set_threads(spreadsim_sim* sim, int threads);

/* Progress reported to the callback during spreadsim_run. */
typedef struct spreadsim_progress {
  spreadsim_stage stage;
  const char* stage_name; /* "fill", "settle", ... (static storage) */
  double time_s;          /* simulated time */
  uint64_t steps;
  double stage_fraction;   /* 0..1 within the stage (spread: tool travel) */
  double overall_fraction; /* 0..1 estimate over the whole run */
  double particle_steps_per_s;
  double eta_s; /* estimated wall time left: each stage's remaining steps at a rate of its own (measured in
                   the current stage, assumed for those to come; README "Progress and ETA") */
  uint64_t particles;
  double kinetic_energy_j;
  /* Since 0.1.1 (appended: the library owns the struct, so older callers are unaffected). */
  double stage_eta_s;   /* of eta_s, the current stage's part */
  int eta_uncertain;    /* 1: eta_s rests on guesses for much of it (a stage not yet started, a rate not yet
                           measured, the settle's end); eta_note says which */
  const char* eta_note; /* "spread not yet started", ...; "" when eta_uncertain is 0. Valid during the call */
  double recent_particle_steps_per_s; /* since the previous report (particle_steps_per_s is the run's average,
                                         over every segment of a resumed run) */
} spreadsim_progress;

/* Return non-zero to stop the run cleanly at the next step boundary. `progress` is valid during the call
 * only. Called on the thread that called spreadsim_run; it must not call functions on the same handle. */
typedef int (*spreadsim_progress_fn)(void* user, const spreadsim_progress* progress);

/* Sets (or, with fn NULL, clears) the handle's progress callback, called about every `interval_s` seconds of
 * wall time (>= 0; 0: at every check) during spreadsim_run. `user` is passed through, not owned. */
SPREADSIM_API spreadsim_status spreadsim_set_progress_callback(spreadsim_sim* sim, spreadsim_progress_fn fn,
                                                               void* user, double interval_s);

/* Events of a run reported to the status callback (since 0.1.1). */
typedef enum spreadsim_event {
  SPREADSIM_EVENT_PROGRESS = 0,   /* a progress report, as the progress callback gets it */
  SPREADSIM_EVENT_CHECKPOINT = 1, /* a checkpoint was written (checkpoint_path) */
  SPREADSIM_EVENT_STOPPED = 2,    /* the run stopped early (stop_reason: "walltime", "stopped") */
  SPREADSIM_EVENT_FINISHED = 3,   /* spreadsim_run returns (stop_reason: "complete", "walltime", ...) */
  SPREADSIM_EVENT_CHECKPOINT_FAILED = 4, /* since 0.1.3: a checkpoint during the run could not be written (a
                                            full disk; checkpoint_path, error): the run goes on, the previous
                                            checkpoint file stays as it was */
  SPREADSIM_EVENT_PILE_CHECK = 5 /* since 0.1.4: the pile check was made (pile): once a handle, at the first
                                    progress report after the tool's contact line passed the window's end or
                                    at the call's end, whichever comes first (a handle made from a checkpoint
                                    past it: at its first report) */
} spreadsim_event;

/* The free pile ahead of the tool when its contact line passed the window's end: what the summary's pile_*
 * keys hold (docs/output.md). Since 0.1.4. */
typedef struct spreadsim_pile_check {
  double time_s;           /* when the check was made [s] */
  double contact_x_m;      /* the tool's contact line then [m] */
  uint64_t particles;      /* particles in the free pile */
  double solid_volume_m3;  /* their solid volume [m^3] */
  double needed_volume_m3; /* what the rest of the window needs (summary key pile_needed_volume_m3) [m^3] */
  int exhausted;           /* 1: less than needed (the run's end reports the pile exhausted) */
} spreadsim_pile_check;

typedef struct spreadsim_status_event {
  spreadsim_event event;
  const spreadsim_progress* progress; /* the run's state at the event */
  double wall_s;                      /* wall time since spreadsim_run began [s] */
  const char* checkpoint_path;        /* CHECKPOINT: the file written; else NULL */
  const char* stop_reason;            /* STOPPED, FINISHED: as spreadsim_get_stop_reason; else NULL */
  const char* error;                  /* CHECKPOINT_FAILED: why (since 0.1.3); else NULL */
  const spreadsim_pile_check* pile;   /* PILE_CHECK: the pile (since 0.1.4); else NULL */
} spreadsim_status_event;

/* Called on the thread that called spreadsim_run; `event` and its strings are valid during the call only. It
 * must not call functions on the same handle. */
typedef void (*spreadsim_status_fn)(void* user, const spreadsim_status_event* event);

/* Sets (or, with fn NULL, clears) the handle's status callback: the run's events during spreadsim_run,
 * progress at the progress callback's interval (spreadsim_set_progress_callback; 1 s when none is set).
 * Since 0.1.1. */
SPREADSIM_API spreadsim_status spreadsim_set_status_callback(spreadsim_sim* sim, spreadsim_status_fn fn,
                                                             void* user);

/* ---- Running
 * ------------------------------------------------------------------------------------------------ */

/* Runs all remaining stages to the end, or until the callback asks to stop or the walltime
 * (spreadsim_set_walltime) is reached (then SPREADSIM_OK, spreadsim_is_done gives 0 and the stop reason is
 * "stopped" or "walltime"; with checkpointing on, a checkpoint of the stopped state is written). A numerical
 * failure gives SPREADSIM_ERR_NUMERICAL; the state stays readable and writable (spreadsim_write_result) but
 * cannot be advanced any more. Returns at once when already done. A later spreadsim_run continues. */
SPREADSIM_API spreadsim_status spreadsim_run(spreadsim_sim* sim);

/* The walltime of each spreadsim_run call: it stops cleanly at the first step boundary after `seconds`
 * (finite, >= 0; 0: no limit, the default) of wall time. Since 0.1.1. */
SPREADSIM_API spreadsim_status spreadsim_set_walltime(spreadsim_sim* sim, double seconds);

/* Checkpoints during spreadsim_run into `path` (replaced atomically, so a killed process leaves a readable
 * one): at the start of a run from step 0, every `every_steps` steps, every `every_sim_s` of simulated time
 * (0: the scene's output.checkpoint_interval) and every `every_wall_s` of wall time (each 0: not by that
 * measure; whichever comes first), and when the run stops early. `path` NULL turns checkpointing off (the
 * default). Negative or non-finite intervals: SPREADSIM_ERR_BAD_INPUT. Since 0.1.1. */
SPREADSIM_API spreadsim_status spreadsim_set_checkpointing(spreadsim_sim* sim, const char* path,
                                                           uint64_t every_steps, double every_sim_s,
                                                           double every_wall_s);

/* ---- Checkpoints (since 0.1.1)
 * ------------------------------------------------------------------------------ */

/* Writes the whole run state to `path` (HDF5, atomically; the state is only read). Continuing from it
 * (spreadsim_create_from_checkpoint) gives bitwise the result of the uninterrupted run, at any thread count.
 * I/O failures: SPREADSIM_ERR_INTERNAL. */
SPREADSIM_API spreadsim_status spreadsim_write_checkpoint(spreadsim_sim* sim, const char* path);
/* A new handle holding the simulation a checkpoint file holds (its scene, with its overrides, is stored in
 * the file), with `threads` worker threads (0: all cores). A missing, corrupt or foreign file:
 * SPREADSIM_ERR_BAD_INPUT, *out NULL. Overrides and threads cannot be changed on such a handle
 * (SPREADSIM_ERR_STATE); callbacks, walltime and checkpointing start unset. */
SPREADSIM_API spreadsim_status spreadsim_create_from_checkpoint(const char* path, int threads,
                                                                spreadsim_sim** out);
/* The same for a run that stages.max_time stopped (since 0.1.2): it goes on from the checkpoint to the later
 * stop `max_time_s` (seconds), bitwise the run given that limit from the start. `max_time_s` must be finite
 * and after the checkpoint's time, and the checkpoint must not be the one written at the stop (the run had
 * ended there): else SPREADSIM_ERR_BAD_INPUT, *out NULL. */
SPREADSIM_API spreadsim_status spreadsim_create_from_checkpoint_until(const char* path, int threads,
                                                                      double max_time_s, spreadsim_sim** out);
/* Advances by `steps` time steps (stages advance as their conditions are met); stops early when done. */
SPREADSIM_API spreadsim_status spreadsim_advance_steps(spreadsim_sim* sim, uint64_t steps);
/* Advances by `seconds` (>= 0, finite) of simulated time; stops early when done. */
SPREADSIM_API spreadsim_status spreadsim_advance_time(spreadsim_sim* sim, double seconds);

/* ---- State
 * -------------------------------------------------------------------------------------------------- */

/* *done = 1 when all stages are finished, else 0. */
SPREADSIM_API spreadsim_status spreadsim_is_done(const spreadsim_sim* sim, int* done);
/* The current stage; `stage_name` (optional) receives its static name. */
SPREADSIM_API spreadsim_status spreadsim_get_stage(const spreadsim_sim* sim, spreadsim_stage* stage,
                                                   const char** stage_name);
/* Simulated time, steps done and the time step (any of the three pointers may be NULL, not all). */
SPREADSIM_API spreadsim_status spreadsim_get_time(const spreadsim_sim* sim, double* time_s, uint64_t* steps,
                                                  double* dt_s);
/* The run's stop reason ("complete", "stopped", "numerical failure: ...", "" while running) as a string. */
SPREADSIM_API spreadsim_status spreadsim_get_stop_reason(const spreadsim_sim* sim, char* buffer,
                                                         size_t capacity, size_t* needed);
/* Number of particles now (particles leaving the domain are removed). */
SPREADSIM_API spreadsim_status spreadsim_particle_count(const spreadsim_sim* sim, size_t* count);
/* Copies N x 3 doubles (x0 y0 z0 x1 ...) [m]; capacity in doubles, needed = 3 N. */
SPREADSIM_API spreadsim_status spreadsim_get_positions(const spreadsim_sim* sim, double* xyz, size_t capacity,
                                                       size_t* needed);
/* Copies N x 3 doubles [m/s]; capacity in doubles, needed = 3 N. */
SPREADSIM_API spreadsim_status spreadsim_get_velocities(const spreadsim_sim* sim, double* vxyz,
                                                        size_t capacity, size_t* needed);
/* Copies N radii [m]; needed = N. */
SPREADSIM_API spreadsim_status spreadsim_get_radii(const spreadsim_sim* sim, double* radius, size_t capacity,
                                                   size_t* needed);
/* Copies N stable particle ids (ascending); needed = N. */
SPREADSIM_API spreadsim_status spreadsim_get_ids(const spreadsim_sim* sim, uint64_t* ids, size_t capacity,
                                                 size_t* needed);

/* ---- Packing fraction (physics.md section 8; window and bins from the scene's [packing])
 * --------------------- */

typedef struct spreadsim_packing_summary {
  double packing_fraction_mean; /* mean of Phi_b over the bins */
  double packing_fraction_std;  /* population standard deviation */
  double mean_layer_height_m;   /* H */
  double layer_height_std_m;
  double empty_bin_fraction;
  int nx, ny; /* bins along x and y */
  int particles_in_window;
} spreadsim_packing_summary;

/* Evaluates the packing-fraction field of the current state (cached until the state changes). */
SPREADSIM_API spreadsim_status spreadsim_packing_summary_get(spreadsim_sim* sim,
                                                             spreadsim_packing_summary* out);

typedef enum spreadsim_field {
  SPREADSIM_FIELD_PACKING_FRACTION = 0, /* Phi_b */
  SPREADSIM_FIELD_LAYER_HEIGHT = 1      /* h_b [m] */
} spreadsim_field;

/* Copies a per-bin field, nx * ny doubles, bin (ix, iy) at iy * nx + ix; needed = nx * ny. `field` is a
   spreadsim_field value, taken as int so that any value a caller passes is checked (SPREADSIM_ERR_BAD_INPUT)
   rather than being undefined behaviour in the library. */
SPREADSIM_API spreadsim_status spreadsim_packing_field(spreadsim_sim* sim, int field, double* values,
                                                       size_t capacity, size_t* needed);

/* ---- Tools (rollers, blades)
 * -------------------------------------------------------------------------------- */

/* Number of tools in the scene (indices 0 .. count-1 in scene order). */
SPREADSIM_API spreadsim_status spreadsim_tool_count(const spreadsim_sim* sim, size_t* count);
/* Copies the tool's name; index >= count is SPREADSIM_ERR_BAD_INPUT. */
SPREADSIM_API spreadsim_status spreadsim_tool_name(const spreadsim_sim* sim, size_t index, char* buffer,
                                                   size_t capacity, size_t* needed);
/* The last recorded sample of the tool's load: force of the particles on the tool [N] and torque about its
 * centre [N m] (either may be NULL), and the sample's simulated time (NULL allowed; NaN and zero loads when
 * no sample was recorded yet). Samples are taken every output.tool_force_interval. */
SPREADSIM_API spreadsim_status spreadsim_tool_last_load(const spreadsim_sim* sim, size_t index,
                                                        double force_n[3], double torque_nm[3],
                                                        double* sample_time_s);

/* ---- Output
 * ------------------------------------------------------------------------------------------------- */

/* Writes DIR/result.h5 and DIR/summary.json (atomically; creates DIR), replacing what DIR holds. I/O failures
 * (a full disk): SPREADSIM_ERR_INTERNAL, with the file and the cause in the message; the files DIR held stay
 * as they were (no partial file is left). */
SPREADSIM_API spreadsim_status spreadsim_write_result(spreadsim_sim* sim, const char* directory);
/* The same, under the CLI's rule for `run` (since 0.1.3): a DIR that holds a run's outputs (a result, a
 * COMPLETE or INCOMPLETE marker, a checkpoint) is refused with SPREADSIM_ERR_BAD_INPUT (the message names DIR
 * and what it holds) unless `overwrite` is non-zero; then those outputs are removed first. */
SPREADSIM_API spreadsim_status spreadsim_write_result_checked(spreadsim_sim* sim, const char* directory,
                                                              int overwrite);

/* ---- Measure (since 0.1.3): a finished run's layer again, without simulating
 * ----------------------------------------- */

/* `spreadsim measure`: evaluates the layer stored in `path` (DIR/result.h5: its final state, or its
 * /snapshots/<snapshot> when snapshot >= 0; DIR/layer.h5: the final state, snapshot must be -1) under the
 * run's scene with `overrides` ("packing.KEY=VALUE" only; any other key is SPREADSIM_ERR_BAD_INPUT naming
 * it) applied after the run's own. With no overrides it gives the run's summary layer entries bit for bit.
 * Writes `out_json` (NULL: DIR/measure/<name>.json, <name> from the state and the overrides) and the field
 * beside it (.h5, result.h5's /field layout), never a file of the run, and copies the JSON text (a flat
 * object: the summary's layer keys, then measured_from, state, state_time_s, overrides, spreadsim_version,
 * scene) to json_out as a string (capacity in chars; (NULL, 0) is a size query, which also writes the
 * files). A rule other than packing.exclude=none asked of a result without stored flags (an older build's)
 * is SPREADSIM_ERR_BAD_INPUT. threads >= 0 (0: all cores). */
SPREADSIM_API spreadsim_status spreadsim_measure(const char* path, const char* const* overrides,
                                                 size_t override_count, int64_t snapshot,
                                                 const char* out_json, int threads, char* json_out,
                                                 size_t capacity, size_t* needed);

#ifdef __cplusplus
}
#endif

#endif /* SPREADSIM_H */
