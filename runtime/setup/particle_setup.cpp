#include "runtime/setup/particle_setup.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "runtime/errors.hpp"
#include "runtime/setup/powder.hpp"

namespace spreadsim {

namespace {

constexpr double kPi = std::numbers::pi;

// The fill: positions for the powder's radii. Spreading scenes: in the reservoir above the piston, on the
// sparse grid (default) or by random sequential addition at stages.fill_volume_fraction; a column that would
// rise out of the removal box is refused with the height it needs (no particle is ever placed where it would
// be removed). Floor-only scenes: the grid over the periodic box (the benchmark beds). An "auto" domain top
// rises above the fill's column (by 1 mm) instead.
std::vector<Vec3> fill_positions(SceneSpec& spec, const std::vector<double>& radii) {
  GeometrySpec& geo = spec.geometry;
  double r_max = 0.0, volume = 0.0;
  for (double r : radii) {
    r_max = std::max(r_max, r);
    volume += 4.0 / 3.0 * kPi * r * r * r;
  }
  const double spacing = 2.0 * r_max * 1.05;
  if (geo.floor_only) {
    const double per_layer = std::floor(geo.box_x_m / spacing) * std::floor(geo.width_y_m / spacing);
    const double layers = std::ceil(static_cast<double>(radii.size()) / std::max(1.0, per_layer));
    return allocate_on_grid(spec.seed, radii, {0.0, 0.0, geo.substrate_z_m},
                            {geo.box_x_m, geo.width_y_m, geo.substrate_z_m + (layers + 1.0) * spacing});
  }
  const double piston_top = geo.substrate_z_m - geo.reservoir_depth_m;
  const double length = geo.reservoir_length_m, width = geo.width_y_m;
  const bool random = spec.stages.fill_method == FillMethod::Random;
  double top = 0.0;
  if (random) {
    top = piston_top + std::max(volume / (length * width * spec.stages.fill_volume_fraction), 2.5 * r_max);
  } else {
    const double per_layer = std::floor(length / spacing) * std::floor(width / spacing);
    if (per_layer < 1) throw InputError("reservoir too small for the largest particle");
    top = piston_top + (std::ceil(static_cast<double>(radii.size()) / per_layer) + 1.0) * spacing;
  }
  if (geo.domain_top_auto) geo.domain_top_z_m = std::max(geo.domain_top_z_m, top + 1e-3);
  if (top > geo.domain_top_z_m) {
    std::ostringstream os;
    os << "geometry: the fill (" << fill_method_name(spec.stages.fill_method) << ", " << radii.size()
       << " particles) needs a column of " << top - piston_top << " m above the piston, up to z = " << top
       << " m, above geometry.domain_top_z = " << geo.domain_top_z_m
       << " m, where particles are removed; raise domain_top_z (or leave it \"auto\"), "
       << (random ? "stages.fill_volume_fraction" : "use stages.fill = \"random\"")
       << ", or the reservoir's length";
    throw InputError(os.str());
  }
  const Vec3 lo{geo.reservoir_x0_m, 0.0, piston_top}, hi{geo.reservoir_x0_m + length, width, top};
  return random ? allocate_random_sequential(spec.seed, radii, lo, hi, true)
                : allocate_on_grid(spec.seed, radii, lo, hi);
}

}  // namespace

double particle_mass(double radius_m, double density_kg_m3) {
  return density_kg_m3 * 4.0 / 3.0 * kPi * radius_m * radius_m * radius_m;
}

std::uint32_t material_index(const SceneSpec& spec, const std::string& name) {
  for (std::size_t k = 0; k < spec.materials.size(); ++k)
    if (spec.materials[k].name == name) return static_cast<std::uint32_t>(k);
  throw InputError("unknown material '" + name + "'");
}

InitialParticles build_initial_particles(SceneSpec& spec) {
  InitialParticles out;
  std::vector<double> radii;
  PowderSpec powder;
  if (spec.powder && spec.powder->count > 0) {
    powder = resolve_powder(*spec.powder);
    out.powder_material = material_index(spec, powder.material);
    radii = generate_radii(spec.seed, powder.count, powder);
  }
  // The default radius is the study's powder median: only a scene without powder and particles uses it.
  out.radius_median_m = spec.powder ? powder.radius_median_m
                                    : (spec.particles.empty() ? 13.4968e-6 : spec.particles.front().radius_m);
  ParticleStore& store = out.store;
  store.reserve(radii.size() + spec.particles.size());
  std::uint64_t next_id = 1;
  if (!radii.empty()) {
    const std::vector<Vec3> at = fill_positions(spec, radii);
    for (std::size_t i = 0; i < radii.size(); ++i) {
      ParticleInit p;
      p.id = next_id++;
      p.position = at[i];
      p.radius = radii[i];
      p.material = out.powder_material;
      p.density = spec.materials[out.powder_material].density_kg_m3;
      add_particle(store, p);
    }
  }
  for (const ExplicitParticle& e : spec.particles) {
    ParticleInit p;
    p.id = next_id++;
    p.position = {e.position_m[0], e.position_m[1], e.position_m[2]};
    p.velocity = {e.velocity_m_s[0], e.velocity_m_s[1], e.velocity_m_s[2]};
    p.angular_velocity = {e.angular_velocity_rad_s[0], e.angular_velocity_rad_s[1],
                          e.angular_velocity_rad_s[2]};
    p.radius = e.radius_m;
    p.material = material_index(spec, e.material);
    p.density = spec.materials[p.material].density_kg_m3;
    add_particle(store, p);
  }
  return out;
}

}  // namespace spreadsim
