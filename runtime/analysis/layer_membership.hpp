// Which particles are part of the spread layer: the packing field must describe the layer the tool
// made, not powder stuck to the tool or a grain lying loose above the bed.
//
// Rules (scene key packing.exclude):
//  - "tool": a particle in contact with, or within the adhesion reach of, a tool surface is on the tool.
//  - "tool_and_detached" (default): also every cluster of particles that is not connected to a supporting
//  body
//    (substrate, piston, reservoir walls) through a chain of contacts; particles on a tool do not conduct (so
//    a cluster hanging from the roller is detached even if it touches the tool's powder further along).
//  - "none": every particle counts.
// Contacts: particle pairs within r_i + r_j + reach, particle-wall within the wall's reach (reach = the
// adhesion cut-off gap plus a nanometre). The result depends on positions only, not on particle order.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "runtime/engine/neighbors.hpp"
#include "runtime/engine/particles.hpp"
#include "runtime/engine/walls.hpp"
#include "runtime/scene/packing_params.hpp"  // LayerExclusion

namespace spreadsim {

struct LayerMembership {
  std::vector<std::uint8_t> in_layer;  // [particles] 1: counted in the layer
  std::vector<std::uint8_t> on_tool;   // [particles] 1: touching or adhering to a tool
  std::size_t on_tool_count = 0, detached_count = 0;
  double on_tool_mass_kg = 0.0, detached_mass_kg = 0.0;
};

// tool_bodies: indices into walls of the tools; every other enabled wall supports.
LayerMembership classify_layer(const ParticleStore& particles, const std::vector<WallBody>& walls,
                               const std::vector<std::size_t>& tool_bodies, const PeriodicBox& box,
                               double reach_m, LayerExclusion mode);

}  // namespace spreadsim
