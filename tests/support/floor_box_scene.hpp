// A scene of explicit spheres on the floor of a periodic 0.5 mm x 0.5 mm box (floor_only), a fixed number of
// steps: the constructed cases of the unit tests (a sphere settling, a jam under a blade, a one-layer bed).
// The caller gives the spheres and appends what its case needs (a tool, numerics keys).
#pragma once
#include <string>

namespace spreadsim::testing {

struct FloorBoxScene {
  std::string name = "floor_box";
  bool adhesion = true;  // false: surface_energy = 0 (no van der Waals term)
  int fixed_steps = 1;
  std::string spheres_um;    // TOML rows "[x, y, z, r], ..." in um
  std::string packing_keys;  // more [packing] keys, one per line ("voxel_size = ...")
  std::string tail;          // more tables, appended last ("[numerics] ...", "[[tool]] ...")

  std::string toml() const {
    return "[scene]\nname = \"" + name + "\"\n[[material]]\nname = \"ti64\"\n" +
           (adhesion ? "" : "surface_energy = 0\n") +
           "[geometry]\nfloor_only = true\nbox_x = \"0.5 mm\"\nwidth_y = \"0.5 mm\"\n"
           "[stages]\nfixed_steps = " +
           std::to_string(fixed_steps) + "\n[particles]\nunit = \"um\"\nxyzr = [" + spheres_um +
           "]\n[packing]\nbin_size = \"100 um\"\n" + packing_keys + tail;
  }
};

}  // namespace spreadsim::testing
