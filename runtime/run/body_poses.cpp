#include "runtime/run/body_poses.hpp"

#include <span>
#include <stdexcept>

#include "runtime/io/h5file.hpp"

namespace spreadsim {

void write_body_poses(H5File& f, const std::string& group, const std::vector<BodyPose>& poses) {
  f.create_group(group + "/bodies");
  for (const BodyPose& p : poses) {
    const std::string g = group + "/bodies/" + p.name;
    f.create_group(g);
    const double centre[3] = {p.centre_m.x, p.centre_m.y, p.centre_m.z};
    f.write_dataset(g + "/centre_m", std::span<const double>(centre));
    const double angle[1] = {p.angle_rad};
    f.write_dataset(g + "/angle_rad", std::span<const double>(angle));
  }
}

std::vector<BodyPose> read_body_poses(const H5Reader& r, const std::string& group) {
  std::vector<BodyPose> out;
  for (const std::string& name : r.list_group(group + "/bodies")) {
    const std::string g = group + "/bodies/" + name;
    const std::vector<double> c = r.read_dataset_double(g + "/centre_m");
    const std::vector<double> a = r.read_dataset_double(g + "/angle_rad");
    if (c.size() != 3 || a.size() != 1) throw std::runtime_error(g + ": not a body pose");
    out.push_back({name, {c[0], c[1], c[2]}, a[0]});
  }
  return out;
}

}  // namespace spreadsim
