/* C consumer of the installed spreadsim C API (built by tests/capi/consumer against an install prefix).
 * Exit status 0 when every check passes; each failed check prints a line.
 * Checks: free fall of untouched particles (v_z = g t), particle read-back (count, finite, ids unique, radii
 * in the scene's range, no particle below the floor by more than the overlap guard), packing fraction in (0,
 * 1), overrides, progress callback and cancellation, tool queries, result file, misuse patterns, two
 * simulations run in two threads giving the same bits as run one after the other and at another thread count,
 * and the run protocol (0.1.1): a checkpoint written and resumed gives bitwise the uninterrupted run, the
 * walltime stops cleanly with a checkpoint that resumes to the same bits, checkpoints come at their step
 * cadence, and the status callback sees the run's events; measure (0.1.3): a finished run's layer
 * evaluated again from result.h5 and layer.h5 gives the summary's values bit for bit, another bin size
 * another field, and keys outside packing.* are refused; the pile check (0.1.4): one PILE_CHECK event a
 * handle, across a stop and a second spreadsim_run, with the summary's pile_* values.
 */
#include <dirent.h>
#include <math.h>
#include <pthread.h>
#include <spreadsim/spreadsim.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int failures = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                              \
    }                                                                          \
  } while (0)

#define CHECK_STATUS(call, expected)                                                               \
  do {                                                                                             \
    spreadsim_status s_ = (call);                                                                  \
    if (s_ != (expected)) {                                                                        \
      fprintf(stderr, "%s:%d: %s gave %s, expected %s (%s)\n", __FILE__, __LINE__, #call,          \
              spreadsim_status_name(s_), spreadsim_status_name(expected), spreadsim_last_error()); \
      ++failures;                                                                                  \
    }                                                                                              \
  } while (0)

#define CHECK_OK(call) CHECK_STATUS(call, SPREADSIM_OK)

/* A few hundred particles falling onto the floor of a periodic 0.5 mm x 0.5 mm box; a blade parked far above
 * them (no contact) gives the tool queries something to report. */
static const char* kScene =
    "[scene]\n"
    "name = \"capi_floor\"\n"
    "seed = 7\n"
    "[powder]\n"
    "count = 200\n"
    "radius_min = \"10 um\"\n"
    "radius_max = \"20 um\"\n"
    "[geometry]\n"
    "floor_only = true\n"
    "box_x = \"0.5 mm\"\n"
    "width_y = \"0.5 mm\"\n"
    "[packing]\n"
    "bin_size = \"100 um\"\n"
    "voxel_size = \"5 um\"\n"
    "[stages]\n"
    "fixed_steps = 1500\n"
    "[[tool]]\n"
    "kind = \"blade\"\n"
    "gap = \"3 mm\"\n"
    "thickness = \"0.1 mm\"\n"
    "height = \"1 mm\"\n"
    "[tool.motion]\n"
    "velocity = 0\n";

static const double kRadiusMin = 10e-6, kRadiusMax = 20e-6, kGravity = 9.81;

/* A test's temporary directory (made by mkdtemp) and every file in it, whatever the run wrote there. */
static void remove_tree(const char* dir) {
  DIR* d = opendir(dir);
  if (d) {
    for (struct dirent* e = readdir(d); e; e = readdir(d)) {
      if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
      char path[1024];
      snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
      remove(path);
    }
    closedir(d);
  }
  CHECK(rmdir(dir) == 0);
}

static spreadsim_sim* make(int threads) {
  spreadsim_sim* sim = NULL;
  spreadsim_status s = spreadsim_create_from_string(kScene, "capi_floor", NULL, 0, threads, &sim);
  if (s != SPREADSIM_OK) {
    fprintf(stderr, "create failed: %s: %s\n", spreadsim_status_name(s), spreadsim_last_error());
    ++failures;
    return NULL;
  }
  return sim;
}

static double* positions_of(spreadsim_sim* sim, size_t* n) {
  size_t needed = 0;
  CHECK_OK(spreadsim_particle_count(sim, n));
  double* xyz = (double*)malloc(sizeof(double) * 3 * (*n + 1));
  CHECK_OK(spreadsim_get_positions(sim, xyz, 3 * *n, &needed));
  CHECK(needed == 3 * *n);
  return xyz;
}

static int compare_u64(const void* a, const void* b) {
  uint64_t x = *(const uint64_t*)a, y = *(const uint64_t*)b;
  return x < y ? -1 : x > y;
}

static void test_version(void) {
  CHECK(spreadsim_version_number() == SPREADSIM_VERSION_NUMBER);
  CHECK(strcmp(spreadsim_version(), SPREADSIM_VERSION_STRING) == 0);
}

/* Particles start on a grid with gaps: until a particle touches something it falls freely, v = (0, 0, -g t).
 */
static void test_free_fall(void) {
  spreadsim_sim* sim = make(2);
  if (!sim) return;
  double t = 0, dt = 0;
  uint64_t steps = 0;
  CHECK_OK(spreadsim_advance_steps(sim, 20));
  CHECK_OK(spreadsim_get_time(sim, &t, &steps, &dt));
  CHECK(steps == 20);
  CHECK(dt > 0 && fabs(t - 20 * dt) <= 1e-12 * t);
  size_t n = 0;
  double* x = positions_of(sim, &n);
  double* v = (double*)malloc(sizeof(double) * 3 * n);
  CHECK_OK(spreadsim_get_velocities(sim, v, 3 * n, NULL));
  double* r = (double*)malloc(sizeof(double) * n);
  CHECK_OK(spreadsim_get_radii(sim, r, n, NULL));
  size_t airborne = 0;
  for (size_t i = 0; i < n; ++i) {
    if (x[3 * i + 2] - r[i] < 1e-6) continue; /* within reach of the floor (adhesion reach ~0.1 um) */
    ++airborne;
    CHECK(v[3 * i + 0] == 0.0 && v[3 * i + 1] == 0.0);
    CHECK(fabs(v[3 * i + 2] + kGravity * t) <= 1e-9 * kGravity * t);
  }
  CHECK(airborne > n / 2);
  free(x);
  free(v);
  free(r);
  CHECK_OK(spreadsim_destroy(sim));
}

/* Runs the scene to the end with a progress callback; reads everything back. */
typedef struct {
  int calls;
  int stop_at; /* stop on this call (0: never) */
  double last_time_s;
  int rate_missing; /* reports whose rate since the previous one was not positive and finite */
} progress_state;

static int on_progress(void* user, const spreadsim_progress* p) {
  progress_state* st = (progress_state*)user;
  ++st->calls;
  st->last_time_s = p->time_s;
  if (!(p->recent_particle_steps_per_s > 0.0 && p->recent_particle_steps_per_s < 1e300)) ++st->rate_missing;
  return st->stop_at != 0 && st->calls >= st->stop_at;
}

static void test_run_and_read_back(void) {
  spreadsim_sim* sim = make(0);
  if (!sim) return;
  progress_state st = {0, 0, 0.0, 0};
  CHECK_OK(spreadsim_set_progress_callback(sim, on_progress, &st, 0.0));
  CHECK_OK(spreadsim_run(sim));
  int done = 0;
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK(done == 1);
  CHECK(st.calls >= 1);
  CHECK(st.rate_missing == 0);
  spreadsim_stage stage;
  const char* stage_name = NULL;
  CHECK_OK(spreadsim_get_stage(sim, &stage, &stage_name));
  CHECK(stage == SPREADSIM_STAGE_DONE && stage_name != NULL);
  uint64_t steps = 0;
  CHECK_OK(spreadsim_get_time(sim, NULL, &steps, NULL));
  CHECK(steps == 1500);
  char reason[64];
  CHECK_OK(spreadsim_get_stop_reason(sim, reason, sizeof reason, NULL));
  CHECK(strcmp(reason, "complete") == 0);

  size_t n = 0;
  double* x = positions_of(sim, &n);
  CHECK(n == 200); /* nothing leaves a periodic box with a floor */
  double* v = (double*)malloc(sizeof(double) * 3 * n);
  double* r = (double*)malloc(sizeof(double) * n);
  uint64_t* ids = (uint64_t*)malloc(sizeof(uint64_t) * n);
  CHECK_OK(spreadsim_get_velocities(sim, v, 3 * n, NULL));
  CHECK_OK(spreadsim_get_radii(sim, r, n, NULL));
  CHECK_OK(spreadsim_get_ids(sim, ids, n, NULL));
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) CHECK(isfinite(x[3 * i + k]) && isfinite(v[3 * i + k]));
    CHECK(r[i] >= kRadiusMin * (1 - 1e-12) && r[i] <= kRadiusMax * (1 + 1e-12));
    CHECK(x[3 * i + 0] >= 0 && x[3 * i + 0] <= 0.5e-3 && x[3 * i + 1] >= 0 && x[3 * i + 1] <= 0.5e-3);
    CHECK(x[3 * i + 2] > 0.5 * r[i]);      /* the overlap guard allows at most half a radius */
    if (i > 0) CHECK(ids[i] > ids[i - 1]); /* ascending, hence unique */
  }
  qsort(ids, n, sizeof ids[0], compare_u64);
  for (size_t i = 1; i < n; ++i) CHECK(ids[i] != ids[i - 1]);

  spreadsim_packing_summary ps;
  CHECK_OK(spreadsim_packing_summary_get(sim, &ps));
  CHECK(ps.nx == 5 && ps.ny == 5);
  CHECK(ps.packing_fraction_mean > 0 && ps.packing_fraction_mean < 1);
  CHECK(ps.mean_layer_height_m > 0 && ps.mean_layer_height_m < 1e-3);
  /* particles still falling at the end are not connected to the floor: left out of the layer
   * (packing.exclude) */
  CHECK(ps.particles_in_window > 0 && ps.particles_in_window <= (int)n);
  size_t needed = 0;
  CHECK_STATUS(spreadsim_packing_field(sim, SPREADSIM_FIELD_PACKING_FRACTION, NULL, 0, &needed),
               SPREADSIM_ERR_BUFFER_TOO_SMALL);
  CHECK(needed == 25);
  double phi[25], h[25], mean = 0;
  CHECK_OK(spreadsim_packing_field(sim, SPREADSIM_FIELD_PACKING_FRACTION, phi, 25, NULL));
  CHECK_OK(spreadsim_packing_field(sim, SPREADSIM_FIELD_LAYER_HEIGHT, h, 25, NULL));
  for (int b = 0; b < 25; ++b) {
    CHECK(isfinite(phi[b]) && phi[b] >= 0 && isfinite(h[b]) && h[b] >= 0);
    mean += phi[b] / 25;
  }
  CHECK(fabs(mean - ps.packing_fraction_mean) <= 1e-12);

  size_t tools = 0;
  CHECK_OK(spreadsim_tool_count(sim, &tools));
  CHECK(tools == 1);
  char name[32];
  CHECK_OK(spreadsim_tool_name(sim, 0, name, sizeof name, &needed));
  CHECK(strcmp(name, "blade") == 0 && needed == 6);
  CHECK_STATUS(spreadsim_tool_name(sim, 0, name, 3, &needed), SPREADSIM_ERR_BUFFER_TOO_SMALL);
  double f[3] = {1, 1, 1}, m[3] = {1, 1, 1}, ts = -1;
  CHECK_OK(spreadsim_tool_last_load(sim, 0, f, m, &ts));
  CHECK(isfinite(ts) && ts >= 0);
  CHECK(f[0] == 0 && f[1] == 0 && f[2] == 0 && m[0] == 0 && m[1] == 0 && m[2] == 0); /* nothing touches it */
  CHECK_STATUS(spreadsim_tool_last_load(sim, 1, f, m, &ts), SPREADSIM_ERR_BAD_INPUT);

  char dir[] = "/tmp/spreadsim_capi_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  CHECK_OK(spreadsim_write_result(sim, dir));
  char path[256];
  snprintf(path, sizeof path, "%s/result.h5", dir);
  FILE* file = fopen(path, "rb");
  CHECK(file != NULL);
  if (file) {
    char magic[8] = {0};
    CHECK(fread(magic, 1, 8, file) == 8 && memcmp(magic, "\211HDF\r\n\032\n", 8) == 0);
    fclose(file);
  }
  remove_tree(dir);

  free(x);
  free(v);
  free(r);
  free(ids);
  CHECK_OK(spreadsim_destroy(sim));
}

static void test_cancel_and_overrides(void) {
  const char* overrides[] = {"powder.count=150", "stages.fixed_steps=400"};
  spreadsim_sim* sim = NULL;
  CHECK_OK(spreadsim_create_from_string(kScene, NULL, overrides, 2, 1, &sim));
  if (!sim) return;
  size_t n = 0;
  CHECK_OK(spreadsim_particle_count(sim, &n));
  CHECK(n == 150);
  CHECK_OK(spreadsim_set_override(sim, "powder.count=120"));
  CHECK_OK(spreadsim_particle_count(sim, &n));
  CHECK(n == 120);
  /* A bad override is refused and not kept. */
  CHECK_STATUS(spreadsim_set_override(sim, "powder.no_such_key=1"), SPREADSIM_ERR_BAD_INPUT);
  CHECK(strstr(spreadsim_last_error(), "no_such_key") != NULL);
  CHECK(strstr(spreadsim_sim_last_error(sim), "no_such_key") != NULL);
  CHECK_STATUS(spreadsim_set_override(sim, "powder.count=-5"), SPREADSIM_ERR_BAD_INPUT);
  CHECK_OK(spreadsim_particle_count(sim, &n));
  CHECK(n == 120);
  CHECK(strcmp(spreadsim_last_error(), "") == 0); /* cleared by the successful call */
  CHECK(strcmp(spreadsim_sim_last_error(sim), "") == 0);
  CHECK_OK(spreadsim_set_threads(sim, 2));
  CHECK_STATUS(spreadsim_set_threads(sim, -1), SPREADSIM_ERR_BAD_INPUT);

  progress_state st = {0, 1, 0.0, 0};
  CHECK_OK(spreadsim_set_progress_callback(sim, on_progress, &st, 0.0));
  CHECK_STATUS(spreadsim_set_progress_callback(sim, on_progress, &st, -1.0), SPREADSIM_ERR_BAD_INPUT);
  CHECK_OK(spreadsim_run(sim));
  int done = 1;
  uint64_t steps = 0;
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK_OK(spreadsim_get_time(sim, NULL, &steps, NULL));
  CHECK(st.calls == 1 && done == 0 && steps > 0 && steps < 400);
  char reason[64];
  CHECK_OK(spreadsim_get_stop_reason(sim, reason, sizeof reason, NULL));
  CHECK(strcmp(reason, "stopped") == 0);
  /* Too late to reconfigure. */
  CHECK_STATUS(spreadsim_set_override(sim, "powder.count=10"), SPREADSIM_ERR_STATE);
  CHECK_STATUS(spreadsim_set_threads(sim, 1), SPREADSIM_ERR_STATE);
  /* Continue by time and then to the end without a callback. */
  double t0 = 0, t1 = 0, dt = 0;
  CHECK_OK(spreadsim_get_time(sim, &t0, NULL, &dt));
  CHECK_OK(spreadsim_advance_time(sim, 10 * dt));
  CHECK_OK(spreadsim_get_time(sim, &t1, NULL, NULL));
  CHECK(fabs(t1 - t0 - 10 * dt) < 0.5 * dt);
  CHECK_STATUS(spreadsim_advance_time(sim, -1.0), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_advance_time(sim, NAN), SPREADSIM_ERR_BAD_INPUT);
  CHECK_OK(spreadsim_set_progress_callback(sim, NULL, NULL, 1.0));
  CHECK_OK(spreadsim_run(sim));
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK_OK(spreadsim_get_time(sim, NULL, &steps, NULL));
  CHECK(done == 1 && steps == 400);
  CHECK_OK(spreadsim_advance_steps(sim, 5)); /* done: nothing happens */
  CHECK_OK(spreadsim_get_time(sim, NULL, &steps, NULL));
  CHECK(steps == 400);
  CHECK_OK(spreadsim_destroy(sim));
}

static void test_misuse(void) {
  spreadsim_sim* sim = (spreadsim_sim*)1;
  /* Bad scenes: the message names the key. */
  CHECK_STATUS(spreadsim_create_from_string("[geometry]\nfloor_only = 3\n", "bad", NULL, 0, 1, &sim),
               SPREADSIM_ERR_BAD_INPUT);
  CHECK(sim == NULL);
  CHECK(strstr(spreadsim_last_error(), "floor_only") != NULL);
  CHECK_STATUS(spreadsim_create_from_string("[geometry\n", "bad", NULL, 0, 1, &sim), SPREADSIM_ERR_BAD_INPUT);
  CHECK(strstr(spreadsim_last_error(), "error") != NULL);
  CHECK_STATUS(spreadsim_create_from_file("/nonexistent/scene.toml", NULL, 0, 1, &sim),
               SPREADSIM_ERR_BAD_INPUT);
  CHECK(strstr(spreadsim_last_error(), "/nonexistent/scene.toml") != NULL);
  CHECK_STATUS(spreadsim_create_from_string(kScene, NULL, NULL, 1, 1, &sim), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_create_from_string(kScene, NULL, NULL, 0, -2, &sim), SPREADSIM_ERR_BAD_INPUT);
  /* NULL arguments. */
  CHECK_STATUS(spreadsim_create_from_string(NULL, NULL, NULL, 0, 1, &sim), SPREADSIM_ERR_NULL);
  CHECK(strlen(spreadsim_last_error()) > 0);
  CHECK_STATUS(spreadsim_create_from_string(kScene, NULL, NULL, 0, 1, NULL), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_run(NULL), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_destroy(NULL), SPREADSIM_ERR_NULL);
  CHECK(strlen(spreadsim_sim_last_error(NULL)) > 0);
  /* A handle that was never issued is refused without being dereferenced. */
  spreadsim_sim* fake = (spreadsim_sim*)(uintptr_t)0x1000;
  size_t n = 0;
  CHECK_STATUS(spreadsim_particle_count(fake, &n), SPREADSIM_ERR_INVALID_HANDLE);
  CHECK(strstr(spreadsim_last_error(), "not live") != NULL);
  CHECK_STATUS(spreadsim_destroy(fake), SPREADSIM_ERR_INVALID_HANDLE);

  sim = make(1);
  if (!sim) return;
  CHECK_STATUS(spreadsim_particle_count(sim, NULL), SPREADSIM_ERR_NULL);
  CHECK(strlen(spreadsim_sim_last_error(sim)) > 0);
  CHECK_STATUS(spreadsim_get_time(sim, NULL, NULL, NULL), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_set_override(sim, NULL), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_write_result(sim, NULL), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_packing_field(sim, 9, NULL, 0, NULL), SPREADSIM_ERR_BAD_INPUT);
  /* Short buffers: nothing copied, `needed` reported. */
  CHECK_OK(spreadsim_particle_count(sim, &n));
  double small[6] = {-1, -1, -1, -1, -1, -1};
  size_t needed = 0;
  CHECK_STATUS(spreadsim_get_positions(sim, small, 6, &needed), SPREADSIM_ERR_BUFFER_TOO_SMALL);
  CHECK(needed == 3 * n && small[0] == -1);
  CHECK(strstr(spreadsim_last_error(), "capacity") != NULL);
  CHECK_STATUS(spreadsim_get_radii(sim, NULL, 0, &needed), SPREADSIM_ERR_BUFFER_TOO_SMALL);
  CHECK(needed == n);
  CHECK_STATUS(spreadsim_get_ids(sim, NULL, n, NULL), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_tool_name(sim, 3, NULL, 0, NULL), SPREADSIM_ERR_BAD_INPUT);
  /* A destroyed handle is detected, also by a second destroy. */
  CHECK_OK(spreadsim_destroy(sim));
  CHECK_STATUS(spreadsim_particle_count(sim, &n), SPREADSIM_ERR_INVALID_HANDLE);
  CHECK_STATUS(spreadsim_destroy(sim), SPREADSIM_ERR_INVALID_HANDLE);
  CHECK(strstr(spreadsim_sim_last_error(sim), "not live") != NULL);
}

/* Overlap guard: at set-up (two spheres 60 % into each other) and during a step (two spheres 1 um apart
 * closing at 4 m/s move ~14 um in one step of ~3.4 us, an overlap of ~0.6 radius). */
static void test_numerical_failure(void) {
  const char* box =
      "[geometry]\nfloor_only = true\nbox_x = \"0.5 mm\"\nwidth_y = \"0.5 mm\"\n"
      "[stages]\nfixed_steps = 10\n";
  char scene[1024];
  spreadsim_sim* sim = NULL;
  snprintf(scene, sizeof scene,
           "%s[particles]\nunit = \"um\"\nxyzr = [[100, 100, 100, 20], [116, 100, 100, 20]]\n", box);
  CHECK_STATUS(spreadsim_create_from_string(scene, "overlap", NULL, 0, 1, &sim), SPREADSIM_ERR_NUMERICAL);
  CHECK(sim == NULL && strstr(spreadsim_last_error(), "overlap") != NULL);
  snprintf(scene, sizeof scene,
           "%s[[particle]]\nposition = [\"100 um\", \"100 um\", \"100 um\"]\nradius = \"20 um\"\n"
           "velocity = [2, 0, 0]\n"
           "[[particle]]\nposition = [\"141 um\", \"100 um\", \"100 um\"]\nradius = \"20 um\"\n"
           "velocity = [-2, 0, 0]\n",
           box);
  CHECK_OK(spreadsim_create_from_string(scene, "collision", NULL, 0, 1, &sim));
  if (!sim) return;
  CHECK_STATUS(spreadsim_advance_steps(sim, 5), SPREADSIM_ERR_NUMERICAL);
  CHECK(strlen(spreadsim_sim_last_error(sim)) > 0);
  CHECK_STATUS(spreadsim_run(sim), SPREADSIM_ERR_STATE);
  CHECK_STATUS(spreadsim_advance_time(sim, 1e-6), SPREADSIM_ERR_STATE);
  char reason[1024];
  CHECK_OK(spreadsim_get_stop_reason(sim, reason, sizeof reason, NULL));
  CHECK(strncmp(reason, "numerical failure", 17) == 0);
  size_t n = 0;
  CHECK_OK(spreadsim_particle_count(sim, &n)); /* still readable */
  CHECK(n == 2);
  CHECK_OK(spreadsim_destroy(sim));
}

/* Two simulations in two threads against the same two one after the other (and at other thread counts). */
typedef struct {
  int threads;
  double* xyz;
  size_t n;
  int ok;
} job;

static void* run_job(void* arg) {
  job* j = (job*)arg;
  j->ok = 0;
  spreadsim_sim* sim = NULL;
  if (spreadsim_create_from_string(kScene, NULL, NULL, 0, j->threads, &sim) != SPREADSIM_OK) return NULL;
  if (spreadsim_set_override(sim, "stages.fixed_steps=600") != SPREADSIM_OK) return NULL;
  if (spreadsim_run(sim) != SPREADSIM_OK) return NULL;
  if (spreadsim_particle_count(sim, &j->n) != SPREADSIM_OK) return NULL;
  j->xyz = (double*)malloc(sizeof(double) * 3 * j->n);
  if (spreadsim_get_positions(sim, j->xyz, 3 * j->n, NULL) != SPREADSIM_OK) return NULL;
  j->ok = spreadsim_destroy(sim) == SPREADSIM_OK;
  return NULL;
}

static void test_threads(void) {
  job par[2] = {{1, NULL, 0, 0}, {2, NULL, 0, 0}};
  job seq[2] = {{2, NULL, 0, 0}, {1, NULL, 0, 0}};
  pthread_t th[2];
  for (int k = 0; k < 2; ++k) CHECK(pthread_create(&th[k], NULL, run_job, &par[k]) == 0);
  for (int k = 0; k < 2; ++k) CHECK(pthread_join(th[k], NULL) == 0);
  for (int k = 0; k < 2; ++k) run_job(&seq[k]);
  for (int k = 0; k < 2; ++k) CHECK(par[k].ok && seq[k].ok);
  if (par[0].ok && par[1].ok && seq[0].ok && seq[1].ok) {
    CHECK(par[0].n == 200 && par[1].n == 200 && seq[0].n == 200 && seq[1].n == 200);
    const size_t bytes = sizeof(double) * 3 * 200;
    CHECK(memcmp(par[0].xyz, seq[1].xyz, bytes) == 0); /* same thread count, parallel vs alone */
    CHECK(memcmp(par[1].xyz, seq[0].xyz, bytes) == 0);
    CHECK(memcmp(par[0].xyz, par[1].xyz, bytes) == 0); /* 1 vs 2 threads */
    /* The particles have moved: the comparison is not of the initial grid. */
    spreadsim_sim* fresh = make(1);
    if (fresh) {
      size_t n0 = 0;
      double* x0 = positions_of(fresh, &n0);
      CHECK(n0 == 200 && memcmp(x0, par[0].xyz, bytes) != 0);
      free(x0);
      spreadsim_destroy(fresh);
    }
  }
  for (int k = 0; k < 2; ++k) {
    free(par[k].xyz);
    free(seq[k].xyz);
  }
}

/* ---- The run protocol: checkpoints, walltime, status events (0.1.1) ---- */

/* The final positions of kScene run to its end from a fresh handle (threads 2). */
static double* uninterrupted_positions(size_t* n) {
  spreadsim_sim* sim = make(2);
  if (!sim) return NULL;
  CHECK_OK(spreadsim_run(sim));
  double* x = positions_of(sim, n);
  CHECK_OK(spreadsim_destroy(sim));
  return x;
}

/* Runs the checkpoint at `path` to its end (threads 1) and compares with `ref` bit for bit. */
static void expect_resumes_to(const char* path, const double* ref, size_t n_ref) {
  spreadsim_sim* sim = NULL;
  CHECK_OK(spreadsim_create_from_checkpoint(path, 1, &sim));
  if (!sim) return;
  /* The scene and state come from the file: no reconfiguration. */
  CHECK_STATUS(spreadsim_set_override(sim, "powder.count=10"), SPREADSIM_ERR_STATE);
  CHECK_STATUS(spreadsim_set_threads(sim, 2), SPREADSIM_ERR_STATE);
  CHECK_OK(spreadsim_run(sim));
  int done = 0;
  uint64_t steps = 0;
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK_OK(spreadsim_get_time(sim, NULL, &steps, NULL));
  CHECK(done == 1 && steps == 1500);
  size_t n = 0;
  double* x = positions_of(sim, &n);
  CHECK(n == n_ref && ref != NULL && memcmp(x, ref, sizeof(double) * 3 * n) == 0);
  free(x);
  CHECK_OK(spreadsim_destroy(sim));
}

static void test_checkpoint_resume(void) {
  size_t n_ref = 0;
  double* ref = uninterrupted_positions(&n_ref);
  char dir[] = "/tmp/spreadsim_capi_ckpt_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  char path[512];
  snprintf(path, sizeof path, "%s/checkpoint.h5", dir);

  spreadsim_sim* sim = make(2);
  if (!sim) return;
  CHECK_OK(spreadsim_advance_steps(sim, 613));
  CHECK_OK(spreadsim_write_checkpoint(sim, path));
  CHECK_STATUS(spreadsim_write_checkpoint(sim, NULL), SPREADSIM_ERR_NULL);
  size_t n_mid = 0;
  double* mid = positions_of(sim, &n_mid);
  CHECK(n_mid == n_ref && memcmp(mid, ref, sizeof(double) * 3 * n_mid) != 0); /* not yet the end */
  free(mid);
  CHECK_OK(spreadsim_destroy(sim));
  expect_resumes_to(path, ref, n_ref);

  /* Unusable files are bad input, and *out is NULL. */
  spreadsim_sim* bad = (spreadsim_sim*)1;
  CHECK_STATUS(spreadsim_create_from_checkpoint("/nonexistent/checkpoint.h5", 1, &bad),
               SPREADSIM_ERR_BAD_INPUT);
  CHECK(bad == NULL);
  FILE* f = fopen(path, "wb");
  CHECK(f != NULL);
  if (f) {
    fputs("not a checkpoint", f);
    fclose(f);
  }
  CHECK_STATUS(spreadsim_create_from_checkpoint(path, 1, &bad), SPREADSIM_ERR_BAD_INPUT);
  CHECK(bad == NULL && strlen(spreadsim_last_error()) > 0);
  CHECK_STATUS(spreadsim_create_from_checkpoint(path, -1, &bad), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_create_from_checkpoint(NULL, 1, &bad), SPREADSIM_ERR_NULL);
  remove_tree(dir);
  free(ref);
}

/* A checkpoint written after the run has finished loads and holds the finished run's particles (before
 * 2026-12-25 the load of a fixed-steps run's end woke its sleepers and the hash check refused the file). */
static void test_finished_run_checkpoint(void) {
  char dir[] = "/tmp/spreadsim_capi_end_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  char path[512];
  snprintf(path, sizeof path, "%s/checkpoint.h5", dir);
  spreadsim_sim* sim = make(2);
  if (!sim) return;
  CHECK_OK(spreadsim_run(sim));
  CHECK_OK(spreadsim_write_checkpoint(sim, path));
  size_t n_end = 0;
  double* end = positions_of(sim, &n_end);
  CHECK_OK(spreadsim_destroy(sim));
  spreadsim_sim* loaded = NULL;
  CHECK_OK(spreadsim_create_from_checkpoint(path, 1, &loaded));
  if (loaded) {
    size_t n = 0;
    double* again = positions_of(loaded, &n);
    CHECK(n == n_end && memcmp(again, end, sizeof(double) * 3 * n) == 0);
    free(again);
    CHECK_OK(spreadsim_destroy(loaded));
  }
  free(end);
  remove_tree(dir);
}

/* A run that stages.max_time stopped goes on from its checkpoint to a later stop (0.1.2): bitwise the run
 * given the later limit from the start (here: none before the scene's end, the uninterrupted run). */
static void test_resume_to_a_later_max_time(void) {
  size_t n_ref = 0;
  double* ref = uninterrupted_positions(&n_ref);
  spreadsim_sim* probe = make(1);
  if (!probe || !ref) return;
  double dt = 0.0;
  CHECK_OK(spreadsim_advance_steps(probe, 1));
  CHECK_OK(spreadsim_get_time(probe, &dt, NULL, NULL));
  CHECK_OK(spreadsim_destroy(probe));
  char early[64];
  snprintf(early, sizeof early, "stages.max_time=%.17g", 900.5 * dt); /* stops after step 900 */
  const char* overrides[] = {early};
  char dir[] = "/tmp/spreadsim_capi_until_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  char path[512], at_stop[512];
  snprintf(path, sizeof path, "%s/checkpoint.h5", dir);
  snprintf(at_stop, sizeof at_stop, "%s/at_stop.h5", dir);
  spreadsim_sim* sim = NULL;
  CHECK_OK(spreadsim_create_from_string(kScene, "capi_floor", overrides, 1, 2, &sim));
  if (!sim) return;
  CHECK_OK(spreadsim_advance_steps(sim, 500));
  CHECK_OK(spreadsim_write_checkpoint(sim, path));
  CHECK_OK(spreadsim_run(sim));
  int done = 0;
  uint64_t steps = 0;
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK_OK(spreadsim_get_time(sim, NULL, &steps, NULL));
  CHECK(done == 1 && steps > 500 && steps < 1500); /* stopped by max_time, before the scene's end */
  CHECK_OK(spreadsim_write_checkpoint(sim, at_stop));
  CHECK_OK(spreadsim_destroy(sim));

  spreadsim_sim* later = NULL;
  CHECK_OK(spreadsim_create_from_checkpoint_until(path, 1, 10.0, &later));
  if (later) {
    CHECK_OK(spreadsim_run(later));
    CHECK_OK(spreadsim_get_time(later, NULL, &steps, NULL));
    CHECK(steps == 1500);
    size_t n = 0;
    double* x = positions_of(later, &n);
    CHECK(n == n_ref && memcmp(x, ref, sizeof(double) * 3 * n) == 0);
    free(x);
    CHECK_OK(spreadsim_destroy(later));
  }
  /* Refused, *out NULL: a stop not after the checkpoint, a time that is no time, the finished run's file. */
  spreadsim_sim* bad = (spreadsim_sim*)1;
  CHECK_STATUS(spreadsim_create_from_checkpoint_until(path, 1, 100.5 * dt, &bad), SPREADSIM_ERR_BAD_INPUT);
  CHECK(bad == NULL && strstr(spreadsim_last_error(), "max_time") != NULL);
  bad = (spreadsim_sim*)1;
  CHECK_STATUS(spreadsim_create_from_checkpoint_until(path, 1, NAN, &bad), SPREADSIM_ERR_BAD_INPUT);
  CHECK(bad == NULL);
  CHECK_STATUS(spreadsim_create_from_checkpoint_until(path, 1, -1.0, &bad), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_create_from_checkpoint_until(at_stop, 1, 10.0, &bad), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_create_from_checkpoint_until(NULL, 1, 10.0, &bad), SPREADSIM_ERR_NULL);
  remove_tree(dir);
  free(ref);
}

typedef struct {
  int progress, checkpoints, stopped, finished, bad_order;
  int eta_fields_ok;
  char last_reason[64];
  char checkpoint_path[512];
  uint64_t checkpoint_steps[8];
} events;

static void on_status(void* user, const spreadsim_status_event* e) {
  events* ev = (events*)user;
  if (ev->finished) ev->bad_order = 1; /* nothing after FINISHED */
  if (!e->progress) ev->bad_order = 1;
  switch (e->event) {
    case SPREADSIM_EVENT_PROGRESS:
      ++ev->progress;
      if (e->progress->eta_note == NULL ||
          (e->progress->eta_uncertain != 0 && e->progress->eta_uncertain != 1) ||
          !(e->progress->eta_s >= 0) || !(e->progress->stage_eta_s <= e->progress->eta_s))
        ev->eta_fields_ok = 0;
      if (e->progress->eta_uncertain == 0 && e->progress->eta_note[0] != '\0') ev->eta_fields_ok = 0;
      break;
    case SPREADSIM_EVENT_CHECKPOINT:
      if (ev->checkpoints < 8) ev->checkpoint_steps[ev->checkpoints] = e->progress->steps;
      ++ev->checkpoints;
      snprintf(ev->checkpoint_path, sizeof ev->checkpoint_path, "%s",
               e->checkpoint_path ? e->checkpoint_path : "");
      break;
    case SPREADSIM_EVENT_STOPPED:
      ++ev->stopped;
      snprintf(ev->last_reason, sizeof ev->last_reason, "%s", e->stop_reason ? e->stop_reason : "(null)");
      break;
    case SPREADSIM_EVENT_FINISHED:
      ++ev->finished;
      snprintf(ev->last_reason, sizeof ev->last_reason, "%s", e->stop_reason ? e->stop_reason : "(null)");
      break;
    case SPREADSIM_EVENT_CHECKPOINT_FAILED: /* none here: these runs write to a disk with space */
    case SPREADSIM_EVENT_PILE_CHECK:        /* none: the floor scene has no spread */
      ev->bad_order = 1;
      break;
  }
}

static int keep_going(void* user, const spreadsim_progress* p) {
  (void)user;
  (void)p;
  return 0;
}

/* A walltime over before the run's first step boundary (1 ns) stops it there: after 300 steps advanced by
 * hand, spreadsim_run stops at once with stop reason "walltime" and a checkpoint of that state (no start
 * checkpoint: the run had begun), which resumes to the uninterrupted run's bits; the handle itself continues
 * to them too once the walltime is lifted. No clock is compared. */
static void test_walltime_stop(void) {
  size_t n_ref = 0;
  double* ref = uninterrupted_positions(&n_ref);
  char dir[] = "/tmp/spreadsim_capi_wall_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  char path[512];
  snprintf(path, sizeof path, "%s/checkpoint.h5", dir);
  spreadsim_sim* sim = make(2);
  if (!sim) return;
  CHECK_STATUS(spreadsim_set_walltime(sim, -1.0), SPREADSIM_ERR_BAD_INPUT);
  CHECK(strstr(spreadsim_last_error(), "-1") != NULL);
  CHECK_STATUS(spreadsim_set_walltime(sim, NAN), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_set_checkpointing(sim, path, 0, -1.0, 0), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_set_checkpointing(sim, "", 0, 0, 0), SPREADSIM_ERR_BAD_INPUT);
  CHECK_OK(spreadsim_advance_steps(sim, 300));
  CHECK_OK(spreadsim_set_walltime(sim, 1e-9));
  CHECK_OK(spreadsim_set_checkpointing(sim, path, 0, 0, 0));
  CHECK_OK(spreadsim_set_progress_callback(sim, keep_going, NULL, 0.0));
  events ev;
  memset(&ev, 0, sizeof ev);
  ev.eta_fields_ok = 1;
  CHECK_OK(spreadsim_set_status_callback(sim, on_status, &ev));
  CHECK_OK(spreadsim_run(sim));
  int done = 1;
  uint64_t steps = 0;
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK_OK(spreadsim_get_time(sim, NULL, &steps, NULL));
  CHECK(done == 0 && steps == 300);
  char reason[64];
  CHECK_OK(spreadsim_get_stop_reason(sim, reason, sizeof reason, NULL));
  CHECK(strcmp(reason, "walltime") == 0);
  CHECK(ev.checkpoints == 1 && ev.checkpoint_steps[0] == 300);
  CHECK(strcmp(ev.checkpoint_path, path) == 0);
  CHECK(ev.stopped == 1 && ev.finished == 1 && ev.bad_order == 0);
  CHECK(strcmp(ev.last_reason, "walltime") == 0);
  CHECK(ev.eta_fields_ok);
  expect_resumes_to(path, ref, n_ref);
  /* The same handle, walltime lifted: on to the end, the same bits. */
  CHECK_OK(spreadsim_set_walltime(sim, 0.0));
  CHECK_OK(spreadsim_set_status_callback(sim, NULL, NULL));
  CHECK_OK(spreadsim_run(sim));
  CHECK_OK(spreadsim_get_stop_reason(sim, reason, sizeof reason, NULL));
  CHECK(strcmp(reason, "complete") == 0);
  size_t n = 0;
  double* x = positions_of(sim, &n);
  CHECK(n == n_ref && memcmp(x, ref, sizeof(double) * 3 * n) == 0);
  free(x);
  CHECK_OK(spreadsim_destroy(sim));
  remove_tree(dir);
  free(ref);
}

/* Checkpoints every 500 steps of a 1500-step run: at the start, at 500 and at 1000 (none at the end: the run
 * is complete), each a state that resumes to the same bits; the run finishes "complete" with no STOPPED. */
static void test_checkpoint_cadence_and_status(void) {
  size_t n_ref = 0;
  double* ref = uninterrupted_positions(&n_ref);
  char dir[] = "/tmp/spreadsim_capi_cad_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  char path[512];
  snprintf(path, sizeof path, "%s/checkpoint.h5", dir);
  spreadsim_sim* sim = make(1);
  if (!sim) return;
  CHECK_OK(spreadsim_set_checkpointing(sim, path, 500, 0, 0));
  events ev;
  memset(&ev, 0, sizeof ev);
  ev.eta_fields_ok = 1;
  CHECK_OK(spreadsim_set_status_callback(sim, on_status, &ev));
  CHECK_OK(spreadsim_run(sim));
  CHECK(ev.checkpoints == 3 && ev.checkpoint_steps[0] == 0 && ev.checkpoint_steps[1] == 500 &&
        ev.checkpoint_steps[2] == 1000);
  CHECK(ev.stopped == 0 && ev.finished == 1 && ev.bad_order == 0 && ev.progress >= 1 && ev.eta_fields_ok);
  CHECK(strcmp(ev.last_reason, "complete") == 0);
  size_t n = 0;
  double* x = positions_of(sim, &n);
  CHECK(n == n_ref && memcmp(x, ref, sizeof(double) * 3 * n) == 0); /* checkpointing changes nothing */
  free(x);
  /* The status callback can be cleared; a done run returns at once. */
  CHECK_OK(spreadsim_set_status_callback(sim, NULL, NULL));
  CHECK_OK(spreadsim_set_checkpointing(sim, NULL, 0, 0, 0));
  CHECK_OK(spreadsim_destroy(sim));
  expect_resumes_to(path, ref, n_ref); /* the one at step 1000 */
  remove_tree(dir);
  free(ref);
}

/* The number after "KEY": in a JSON text (pretty or compact); NAN when absent. */
static double json_number_of(const char* json, const char* key) {
  char pattern[128];
  snprintf(pattern, sizeof pattern, "\"%s\":", key);
  const char* at = strstr(json, pattern);
  if (!at) return NAN;
  return strtod(at + strlen(pattern), NULL); /* strtod skips the pretty form's space */
}

static char* read_text(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long size = ftell(f);
  fseek(f, 0, SEEK_SET);
  char* text = (char*)calloc((size_t)size + 1, 1);
  if (fread(text, 1, (size_t)size, f) != (size_t)size) text[0] = 0;
  fclose(f);
  return text;
}

static void test_measure(void) {
  spreadsim_sim* sim = make(0);
  if (!sim) return;
  CHECK_OK(spreadsim_run(sim));
  char dir[] = "/tmp/spreadsim_capi_measure_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  CHECK_OK(spreadsim_write_result(sim, dir));
  CHECK_OK(spreadsim_destroy(sim));
  char result[512], layer[512], summary_path[512], out[512], out_h5[512];
  snprintf(result, sizeof result, "%s/result.h5", dir);
  snprintf(layer, sizeof layer, "%s/layer.h5", dir);
  snprintf(summary_path, sizeof summary_path, "%s/summary.json", dir);
  snprintf(out, sizeof out, "%s/other.json", dir);
  snprintf(out_h5, sizeof out_h5, "%s/other.h5", dir);
  char* summary = read_text(summary_path);
  CHECK(summary != NULL);
  if (!summary) return;
  const char* keys[] = {"packing_fraction_mean", "packing_fraction_std", "mean_layer_height_m",
                        "layer_height_std_m",    "empty_bin_fraction",   "excluded_detached_mass_kg"};

  size_t needed = 0;
  CHECK_STATUS(spreadsim_measure(result, NULL, 0, -1, out, 1, NULL, 0, &needed),
               SPREADSIM_ERR_BUFFER_TOO_SMALL);
  CHECK(needed > 100);
  const size_t cap = needed + 4096; /* the overrides below lengthen the text (the scene is in it) */
  char* json = (char*)malloc(cap);
  const char* sources[] = {result, layer};
  for (int k = 0; k < 2; ++k) {
    CHECK_OK(spreadsim_measure(sources[k], NULL, 0, -1, out, 2, json, cap, NULL));
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; ++i) {
      const double a = json_number_of(json, keys[i]), b = json_number_of(summary, keys[i]);
      CHECK(isfinite(a) && memcmp(&a, &b, sizeof a) == 0); /* bit for bit */
    }
  }
  FILE* written = fopen(out_h5, "rb");
  CHECK(written != NULL);
  if (written) fclose(written);

  const char* wider[] = {"packing.bin_size=250 um"};
  CHECK_OK(spreadsim_measure(result, wider, 1, -1, out, 0, json, cap, NULL));
  CHECK(json_number_of(json, "packing_fraction_std") != json_number_of(summary, "packing_fraction_std"));
  CHECK(strstr(json, "\"overrides\":\"packing.bin_size=250 um\"") != NULL);

  const char* physics[] = {"numerics.freeze=false"};
  CHECK_STATUS(spreadsim_measure(result, physics, 1, -1, out, 0, json, cap, NULL), SPREADSIM_ERR_BAD_INPUT);
  CHECK(strstr(spreadsim_last_error(), "numerics.freeze") != NULL);
  CHECK_STATUS(spreadsim_measure(result, NULL, 0, 0, out, 0, json, cap, NULL), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_measure(result, NULL, 0, -2, out, 0, json, cap, NULL), SPREADSIM_ERR_BAD_INPUT);
  CHECK_STATUS(spreadsim_measure(result, NULL, 0, -1, summary_path, 0, json, cap, NULL),
               SPREADSIM_ERR_BAD_INPUT); /* never a file of the run */
  CHECK_STATUS(spreadsim_measure(NULL, NULL, 0, -1, out, 0, json, cap, NULL), SPREADSIM_ERR_NULL);
  CHECK_STATUS(spreadsim_measure(summary_path, NULL, 0, -1, out, 0, json, cap, NULL),
               SPREADSIM_ERR_BAD_INPUT);
  char* after = read_text(summary_path);
  CHECK(after != NULL && strcmp(after, summary) == 0);
  free(after);
  free(json);
  free(summary);
  remove_tree(dir);
}

/* ---- A full disk (0.1.3): SPREADSIM_FAIL_WRITES (set in main) makes the writes into spreadsim_capi_full_*
 * fail as on a full disk ---- */

static void on_status_full(void* user, const spreadsim_status_event* e) {
  if (e->event != SPREADSIM_EVENT_CHECKPOINT_FAILED) return;
  ++*(int*)user;
  CHECK(e->checkpoint_path != NULL && strstr(e->checkpoint_path, "checkpoint.h5") != NULL);
  CHECK(e->error != NULL && strstr(e->error, "No space left on device") != NULL);
}

static int exists_in(const char* dir, const char* file) {
  char path[512];
  snprintf(path, sizeof path, "%s/%s", dir, file);
  return access(path, F_OK) == 0;
}

/* ---- The pile check (0.1.4): a blade spreads 300 particles (the shared mini spreading scene). */
static const char* kSpreadScene =
    "[scene]\nname = \"capi_spread\"\nseed = 3\n"
    "[[material]]\nname = \"ti64\"\nsurface_energy = \"0.64 mJ/m^2\"\n"
    "[powder]\ncount = 300\nradius_median = \"30 um\"\nsigma_ln = 0.1\nradius_min = \"25 um\"\n"
    "radius_max = \"35 um\"\n"
    "[geometry]\nwidth_y = \"0.3 mm\"\nreservoir_length = \"0.4 mm\"\nreservoir_depth = \"0.3 mm\"\n"
    "bed_length = \"0.6 mm\"\ndomain_top_z = \"2 mm\"\n"
    "[stages]\nfill = \"random\"\nspread_velocity = \"0.1 m/s\"\nsettle_max_time = \"2 ms\"\n"
    "piston_speed = \"0.1 m/s\"\nfinal_settle_time = \"1 ms\"\n"
    "[[tool]]\nkind = \"blade\"\nname = \"blade\"\nthickness = \"0.2 mm\"\nheight = \"0.5 mm\"\n"
    "gap = \"80 um\"\nstart_x = \"-0.5 mm\"\nend_x = \"0.9 mm\"\n"
    "[packing]\nwindow_start = \"0.1 mm\"\nwindow_length = \"0.4 mm\"\nbin_size = \"100 um\"\n"
    "voxel_size = \"5 um\"\n";

typedef struct {
  int pile_events, pile_null_elsewhere, after_finished, finished, stop_after_pile;
  spreadsim_pile_check pile;
} pile_events;

static void on_pile_status(void* user, const spreadsim_status_event* e) {
  pile_events* ev = (pile_events*)user;
  if (e->event == SPREADSIM_EVENT_FINISHED) ++ev->finished;
  if (e->event != SPREADSIM_EVENT_PILE_CHECK) {
    if (e->pile != NULL) ev->pile_null_elsewhere = 0;
    return;
  }
  if (ev->finished) ev->after_finished = 1;
  ++ev->pile_events;
  if (e->pile) ev->pile = *e->pile;
}

/* Stops the run at the first report after the pile check (the status callback has seen it by then). */
static int stop_after_pile(void* user, const spreadsim_progress* p) {
  (void)p;
  const pile_events* ev = (const pile_events*)user;
  return ev->stop_after_pile && ev->pile_events > 0;
}

static void test_pile_check_event(void) {
  spreadsim_sim* sim = NULL;
  CHECK_OK(spreadsim_create_from_string(kSpreadScene, "capi_spread", NULL, 0, 1, &sim));
  if (!sim) return;
  pile_events ev;
  memset(&ev, 0, sizeof ev);
  ev.pile_null_elsewhere = 1;
  ev.stop_after_pile = 1;
  CHECK_OK(spreadsim_set_status_callback(sim, on_pile_status, &ev));
  CHECK_OK(spreadsim_set_progress_callback(sim, stop_after_pile, &ev, 0.0));
  CHECK_OK(spreadsim_run(sim)); /* stops just after the check */
  int done = 1;
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK(done == 0 && ev.pile_events == 1);
  ev.stop_after_pile = 0;
  ev.finished = 0;
  CHECK_OK(spreadsim_run(sim)); /* on to the end: no second announcement */
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK(done == 1 && ev.pile_events == 1 && ev.finished == 1 && ev.after_finished == 0);
  CHECK(ev.pile_null_elsewhere);
  char dir[] = "/tmp/spreadsim_capi_pile_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  CHECK_OK(spreadsim_write_result(sim, dir));
  CHECK_OK(spreadsim_destroy(sim));
  char summary_path[512];
  snprintf(summary_path, sizeof summary_path, "%s/summary.json", dir);
  char* summary = read_text(summary_path);
  CHECK(summary != NULL);
  if (summary) {
    const double values[] = {ev.pile.time_s, ev.pile.contact_x_m, (double)ev.pile.particles,
                             ev.pile.solid_volume_m3, ev.pile.needed_volume_m3};
    const char* keys[] = {"pile_check_time_s", "pile_contact_x_m", "pile_particles", "pile_solid_volume_m3",
                          "pile_needed_volume_m3"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; ++i) {
      const double b = json_number_of(summary, keys[i]);
      CHECK(isfinite(values[i]) && memcmp(&values[i], &b, sizeof b) == 0); /* bit for bit */
    }
    CHECK(ev.pile.particles > 0 && ev.pile.solid_volume_m3 > 0 && ev.pile.needed_volume_m3 > 0);
    CHECK(ev.pile.exhausted == (strstr(summary, "\"pile_exhausted\": true") != NULL ||
                                strstr(summary, "\"pile_exhausted\":true") != NULL));
    free(summary);
  }
  remove_tree(dir);
}

static void test_full_disk(void) {
  char dir[] = "/tmp/spreadsim_capi_full_XXXXXX";
  CHECK(mkdtemp(dir) != NULL);
  char path[512];
  snprintf(path, sizeof path, "%s/checkpoint.h5", dir);
  spreadsim_sim* sim = make(1);
  if (!sim) return;
  /* Checkpoints at 0 (written), 500 and 1000 (failing): events, and the run goes on to its end. */
  int failed = 0;
  CHECK_OK(spreadsim_set_checkpointing(sim, path, 500, 0, 0));
  CHECK_OK(spreadsim_set_status_callback(sim, on_status_full, &failed));
  CHECK_OK(spreadsim_run(sim));
  CHECK(failed == 2);
  int done = 0;
  CHECK_OK(spreadsim_is_done(sim, &done));
  CHECK(done == 1);
  /* The writes fail with the file and the cause, and leave no file behind. */
  CHECK_STATUS(spreadsim_write_result(sim, dir), SPREADSIM_ERR_INTERNAL);
  CHECK(strstr(spreadsim_last_error(), "result.h5.tmp") != NULL);
  CHECK(strstr(spreadsim_last_error(), "No space left on device") != NULL);
  CHECK(!exists_in(dir, "result.h5") && !exists_in(dir, "result.h5.tmp") &&
        !exists_in(dir, "checkpoint.h5.tmp"));
  CHECK_STATUS(spreadsim_write_checkpoint(sim, path), SPREADSIM_ERR_INTERNAL);
  /* The first checkpoint is intact. */
  spreadsim_sim* again = NULL;
  CHECK_OK(spreadsim_create_from_checkpoint(path, 1, &again));
  if (again) CHECK_OK(spreadsim_destroy(again));
  /* spreadsim_write_result_checked refuses a directory that holds a run, unless told to overwrite. */
  CHECK_STATUS(spreadsim_write_result_checked(sim, dir, 0), SPREADSIM_ERR_BAD_INPUT);
  CHECK(strstr(spreadsim_last_error(), "a checkpoint (checkpoint.h5)") != NULL);
  CHECK(exists_in(dir, "checkpoint.h5"));
  char fresh[] = "/tmp/spreadsim_capi_new_XXXXXX";
  CHECK(mkdtemp(fresh) != NULL);
  CHECK_OK(spreadsim_write_result_checked(sim, fresh, 0));
  CHECK_STATUS(spreadsim_write_result_checked(sim, fresh, 0), SPREADSIM_ERR_BAD_INPUT);
  CHECK(strstr(spreadsim_last_error(), "a result (result.h5)") != NULL);
  CHECK_OK(spreadsim_write_result_checked(sim, fresh, 1));
  CHECK(exists_in(fresh, "result.h5") && exists_in(fresh, "summary.json"));
  CHECK_OK(spreadsim_destroy(sim));
  remove_tree(dir);
  remove_tree(fresh);
}

int main(void) {
  /* Read at the first write: only the files of test_full_disk match. */
  setenv("SPREADSIM_FAIL_WRITES",
         "*/spreadsim_capi_full_*/result.h5,*/spreadsim_capi_full_*/checkpoint.h5@2-", 1);
  test_version();
  test_misuse();
  test_free_fall();
  test_run_and_read_back();
  test_cancel_and_overrides();
  test_numerical_failure();
  test_threads();
  test_checkpoint_resume();
  test_finished_run_checkpoint();
  test_resume_to_a_later_max_time();
  test_walltime_stop();
  test_checkpoint_cadence_and_status();
  test_measure();
  test_pile_check_event();
  test_full_disk();
  if (failures) {
    fprintf(stderr, "test_capi: %d check(s) failed\n", failures);
    return 1;
  }
  printf("test_capi: all checks passed (spreadsim %s)\n", spreadsim_version());
  return 0;
}
