// The walls' and tools' poses at one moment, stored with each particle snapshot (result.h5 and checkpoint
// /snapshots/<k>/bodies/<name>/{centre_m, angle_rad}) so that a picture or an analysis of the snapshot places
// the roller, the blade and the piston where they were, without interpolating the tool series.
#pragma once
#include <string>
#include <vector>

#include "kernels/math/vec3.hpp"

namespace spreadsim {

class H5File;
class H5Reader;

struct BodyPose {
  std::string name;
  Vec3 centre_m{};         // the body's origin (a roller's axis, a blade's reference point) in the world
  double angle_rad = 0.0;  // its rotation about +y from its rest pose
};

// GROUP/bodies/<name>/{centre_m (3), angle_rad (1)}.
void write_body_poses(H5File& f, const std::string& group, const std::vector<BodyPose>& poses);
// The poses under GROUP/bodies in name order; throws std::runtime_error when they are missing or malformed.
std::vector<BodyPose> read_body_poses(const H5Reader& r, const std::string& group);

}  // namespace spreadsim
