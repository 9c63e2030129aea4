// Set-up of the particles a scene asks for: the generated powder in its fill (the reservoir above the piston,
// or the periodic box of a floor-only bed), then the explicit [[particle]] entries. Stable ids run from 1 in
// that order.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/engine/particles.hpp"
#include "runtime/scene/scene_spec.hpp"

namespace spreadsim {

struct InitialParticles {
  ParticleStore store;
  std::uint32_t powder_material = 0;  // index into SceneSpec::materials
  double radius_median_m = 0.0;       // the powder's median radius (or the first explicit particle's)
};

// Index of a material by its name; unknown names are an InputError.
std::uint32_t material_index(const SceneSpec& spec, const std::string& name);

// The particles of the scene. An "auto" domain top is raised above the fill's column here (the spec is
// updated); a fill that would rise above a fixed domain top is refused with the height it needs.
InitialParticles build_initial_particles(SceneSpec& spec);

double particle_mass(double radius_m, double density_kg_m3);

}  // namespace spreadsim
