#include "runtime/analysis/layer_sample.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "runtime/errors.hpp"

namespace spreadsim {

const LayerExclusionTally& LayerSample::tally(LayerExclusion rule) const {
  static const LayerExclusionTally kNothing{};
  switch (rule) {
    case LayerExclusion::Tool:
      return tool;
    case LayerExclusion::ToolAndDetached:
      return tool_and_detached;
    case LayerExclusion::None:
      break;
  }
  return kNothing;
}

LayerSample make_layer_sample(const ParticleStore& p, const LayerMembership& lm, double time_s) {
  const std::size_t n = p.size();
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return p.id[a] < p.id[b]; });
  LayerSample s;
  s.time_s = time_s;
  s.id.resize(n);
  s.position.resize(n);
  s.radius.resize(n);
  s.material.resize(n);
  s.in_layer_tool.resize(n);
  s.in_layer_tool_and_detached.resize(n);
  s.on_tool.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = order[k];
    s.id[k] = static_cast<std::int64_t>(p.id[i]);
    s.position[k] = p.position[i];
    s.radius[k] = p.radius[i];
    s.material[k] = static_cast<std::int64_t>(p.material[i]);
    s.on_tool[k] = lm.on_tool[i];
    s.in_layer_tool[k] = lm.on_tool[i] ? 0 : 1;
    s.in_layer_tool_and_detached[k] = lm.in_layer[i];
  }
  s.tool = {lm.on_tool_count, 0, lm.on_tool_mass_kg, 0.0};
  s.tool_and_detached = {lm.on_tool_count, lm.detached_count, lm.on_tool_mass_kg, lm.detached_mass_kg};
  return s;
}

PackingOptions layer_packing_options(const SceneSpec& spec) {
  PackingOptions o;
  static_cast<PackingParams&>(o) = spec.packing;  // the shared parameters, as the parser checked them
  o.y0_m = 0.0;
  o.width_y_m = spec.geometry.width_y_m;
  o.substrate_z_m = spec.geometry.substrate_z_m;
  if (!spec.geometry.floor_only) {
    o.window_x0_m = spec.packing.window_start_m;  // the bed starts at x = 0
    o.window_length_m = spec.packing.window_length_m;
  } else {
    o.window_x0_m = 0.0;
    o.window_length_m = spec.geometry.box_x_m;
    o.period_x_m = spec.geometry.box_x_m;
  }
  return o;
}

LayerReport evaluate_layer_sample(Device& device, const LayerSample& s, const SceneSpec& spec) {
  const LayerExclusion rule = spec.packing.exclude;
  const std::vector<std::uint8_t>* keep = nullptr;
  if (rule != LayerExclusion::None) {
    if (!s.has_flags() && !s.id.empty())
      throw InputError(std::string("packing.exclude = \"") + layer_exclusion_name(rule) +
                       "\" needs the in-layer flags of each rule, which this state does not store (written "
                       "by an older build); only packing.exclude=none can be evaluated from it");
    keep = rule == LayerExclusion::Tool ? &s.in_layer_tool : &s.in_layer_tool_and_detached;
  }
  std::vector<double> x, y, z, radius;
  x.reserve(s.size());
  y.reserve(s.size());
  z.reserve(s.size());
  radius.reserve(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (keep != nullptr && !(*keep)[k]) continue;
    x.push_back(s.position[k].x);
    y.push_back(s.position[k].y);
    z.push_back(s.position[k].z);
    radius.push_back(s.radius[k]);
  }
  LayerReport report;
  const LayerExclusionTally& t = s.tally(rule);
  report.excluded_on_tool = t.on_tool;
  report.excluded_detached = t.detached;
  report.excluded_on_tool_mass_kg = t.on_tool_mass_kg;
  report.excluded_detached_mass_kg = t.detached_mass_kg;
  report.field = evaluate_packing(device, x, y, z, radius, layer_packing_options(spec));
  return report;
}

LayerSample layer_sample_strip(const LayerSample& s, double x_lo, double x_hi) {
  LayerSample out;
  out.time_s = s.time_s;
  out.tool = s.tool;
  out.tool_and_detached = s.tool_and_detached;
  const bool flags = s.has_flags(), material = s.material.size() == s.size();
  for (std::size_t k = 0; k < s.size(); ++k) {
    const double x = s.position[k].x;
    if (!(x >= x_lo && x <= x_hi)) continue;
    out.id.push_back(s.id[k]);
    out.position.push_back(s.position[k]);
    out.radius.push_back(s.radius[k]);
    if (material) out.material.push_back(s.material[k]);
    if (flags) {
      out.in_layer_tool.push_back(s.in_layer_tool[k]);
      out.in_layer_tool_and_detached.push_back(s.in_layer_tool_and_detached[k]);
      out.on_tool.push_back(s.on_tool[k]);
    }
  }
  return out;
}

}  // namespace spreadsim
