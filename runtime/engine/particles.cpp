#include "runtime/engine/particles.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

namespace spreadsim {

void add_particle(ParticleStore& s, const ParticleInit& p) {
  auto fail = [&](const std::string& what) {
    std::ostringstream os;
    os << "particle id " << p.id << ": " << what;
    throw std::invalid_argument(os.str());
  };
  if (!is_finite(p.position)) fail("position is not finite");
  if (!is_finite(p.velocity) || !is_finite(p.angular_velocity)) fail("velocity is not finite");
  if (!(p.radius > 0.0) || !std::isfinite(p.radius))
    fail("radius " + std::to_string(p.radius) + " m must be > 0");
  if (!(p.density > 0.0) || !std::isfinite(p.density))
    fail("density " + std::to_string(p.density) + " kg/m^3 must be > 0 (zero mass)");
  const double mass = p.density * 4.0 / 3.0 * std::numbers::pi * p.radius * p.radius * p.radius;
  if (!(mass > 0.0) || !std::isfinite(1.0 / mass)) fail("mass underflows");
  s.position.push_back(p.position);
  s.velocity.push_back(p.velocity);
  s.angular_velocity.push_back(p.angular_velocity);
  s.force.push_back({});
  s.torque.push_back({});
  s.radius.push_back(p.radius);
  s.inv_mass.push_back(1.0 / mass);
  s.inv_inertia.push_back(1.0 / (0.4 * mass * p.radius * p.radius));
  s.material.push_back(p.material);
  s.id.push_back(p.id);
  s.asleep.push_back(0);
  s.quiet_checks.push_back(0);
}

}  // namespace spreadsim
