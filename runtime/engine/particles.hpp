// Structure-of-arrays particle storage. Every per-particle array is declared once, in
// SPREADSIM_PARTICLE_FIELDS; allocation, reordering after the cell sort, checkpoints and output all iterate
// that table, so a new field cannot be forgotten in one of them.
#pragma once
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/math/vec3.hpp"

namespace spreadsim {

//  X(type, member, output name, unit / meaning)
#define SPREADSIM_PARTICLE_FIELDS(X)                                                      \
  X(Vec3, position, "position", "m; centre, wrapped into the periodic box")               \
  X(Vec3, velocity, "velocity", "m/s")                                                    \
  X(Vec3, angular_velocity, "angular_velocity", "rad/s")                                  \
  X(Vec3, force, "force", "N; contact + adhesion, no gravity")                            \
  X(Vec3, torque, "torque", "N m")                                                        \
  X(double, radius, "radius", "m")                                                        \
  X(double, inv_mass, "inv_mass", "1/kg")                                                 \
  X(double, inv_inertia, "inv_inertia", "1/(kg m^2); 1/(0.4 m r^2)")                      \
  X(std::uint32_t, material, "material", "index into the scene's materials")              \
  X(std::uint64_t, id, "id", "stable id, unchanged by reordering")                        \
  X(std::uint8_t, asleep, "asleep", "1: frozen by numerics.freeze (held still, skipped)") \
  X(std::uint32_t, quiet_checks, "quiet_checks", "consecutive freeze checks the particle was quiet")

struct ParticleStore {
#define SPREADSIM_DECLARE(type, member, name, unit) std::vector<type> member;
  SPREADSIM_PARTICLE_FIELDS(SPREADSIM_DECLARE)
#undef SPREADSIM_DECLARE

  std::size_t size() const { return position.size(); }

  void resize(std::size_t n) {
#define SPREADSIM_RESIZE(type, member, name, unit) member.resize(n);
    SPREADSIM_PARTICLE_FIELDS(SPREADSIM_RESIZE)
#undef SPREADSIM_RESIZE
  }

  // Room for n particles in every field: a store filled by add_particle holds exactly what it needs, not
  // up to twice that (std::vector's doubling; 4 MB at 105,000 particles).
  void reserve(std::size_t n) {
#define SPREADSIM_RESERVE(type, member, name, unit) member.reserve(n);
    SPREADSIM_PARTICLE_FIELDS(SPREADSIM_RESERVE)
#undef SPREADSIM_RESERVE
  }

  // Calls f(name, vector&) for every field.
  template <class F>
  void for_each_field(F&& f) {
#define SPREADSIM_VISIT(type, member, name, unit) f(name, member);
    SPREADSIM_PARTICLE_FIELDS(SPREADSIM_VISIT)
#undef SPREADSIM_VISIT
  }
  template <class F>
  void for_each_field(F&& f) const {
#define SPREADSIM_VISIT(type, member, name, unit) f(name, member);
    SPREADSIM_PARTICLE_FIELDS(SPREADSIM_VISIT)
#undef SPREADSIM_VISIT
  }
};

// A particle as given by a caller (scene, test, C API): validated by add_particle.
struct ParticleInit {
  Vec3 position;
  Vec3 velocity{};
  Vec3 angular_velocity{};
  double radius = 0.0;
  double density = 0.0;
  std::uint32_t material = 0;
  std::uint64_t id = 0;
};

// Appends a particle; throws std::invalid_argument naming the particle and the bad value.
void add_particle(ParticleStore& store, const ParticleInit& p);

// An index that is not there: a particle or pair removed, an id with no old row.
inline constexpr std::uint32_t kNoIndex = 0xffffffffu;

}  // namespace spreadsim
