// Set-up of the run's bounds and guards from the scene: where particles are kept (outside: removed and
// counted by cause), the speed guard, and the freeze of settled particles (numerics.freeze).
#pragma once
#include "runtime/engine/particles.hpp"
#include "runtime/engine/system.hpp"
#include "runtime/scene/scene_spec.hpp"
#include "runtime/setup/body_setup.hpp"

namespace spreadsim {

// keep_lo / keep_hi, and for spreading scenes the bed's end (beyond it and below the substrate: fallen off).
void set_removal_bounds(const SceneSpec& spec, const SceneBodies& bodies, SystemModel& model);

// The fastest point of any moving body: the piston and every tool's rim (translation, rotation, oscillation).
double fastest_body_speed_m_s(const SceneSpec& spec);

// The scene's fastest physical speeds: of any body point (wall_m_s), and the largest of that, the free fall
// over the domain's height under the scene's gravity and the particles' own initial speeds (scale_m_s: the
// speed guard's scale and the Hertz time step's impact speed).
struct SceneSpeeds {
  double wall_m_s = 0.0;
  double scale_m_s = 0.0;
};
SceneSpeeds scene_speeds(const SceneSpec& spec, const ParticleStore& particles);

// Speed guard: numerics.max_speed_factor x the scene's speed scale.
void set_speed_guard(const SceneSpec& spec, const SceneSpeeds& speeds, SystemModel& model);

// numerics.freeze's model; needs model.dt_s. Disabled when the scene does not ask for it.
FreezeModel freeze_model(const SceneSpec& spec, const ParticleStore& particles, double dt_s);

}  // namespace spreadsim
