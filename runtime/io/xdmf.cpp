#include "runtime/io/xdmf.hpp"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <stdexcept>

#include "runtime/io/atomic_file.hpp"
#include "runtime/io/json.hpp"

namespace spreadsim {
namespace {

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out.push_back(c);
    }
  }
  return out;
}

std::string data_item(const std::string& dims, const char* number_type, const std::string& h5_reference,
                      const std::string& dataset) {
  return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number_type +
         "\" Precision=\"8\" Format=\"HDF\">" + xml_escape(h5_reference + ":" + dataset) + "</DataItem>";
}

}  // namespace

void write_particle_snapshot(H5File& file, const std::string& group, double time_s,
                             std::span<const Vec3> position_m, std::span<const double> radius_m,
                             std::span<const Vec3> velocity_m_s, std::span<const std::int64_t> id,
                             const H5WriteOptions& options) {
  const std::size_t n = position_m.size();
  if (radius_m.size() != n || velocity_m_s.size() != n || id.size() != n)
    throw std::invalid_argument(
        "write_particle_snapshot: position, radius, velocity and id differ in length");
  file.create_group(group);
  file.write_dataset_vec3(group + "/position", position_m, options);
  file.write_dataset(group + "/radius", radius_m, {}, options);
  file.write_dataset_vec3(group + "/velocity", velocity_m_s, options);
  file.write_dataset(group + "/id", id, {}, options);
  // Polyvertex connectivity 0..N-1: Xdmf3 makes no cells without it (points only, no vertex cells).
  std::vector<std::int64_t> vertex(n);
  for (std::size_t i = 0; i < n; ++i) vertex[i] = static_cast<std::int64_t>(i);
  file.write_dataset(group + "/vertex", vertex, {}, options);
  file.write_attribute_double(group, "time_s", time_s);
  file.write_attribute_int64(group, "count", static_cast<std::int64_t>(n));
}

std::vector<XdmfSnapshot> list_particle_snapshots(const H5Reader& file, const std::string& parent) {
  std::vector<XdmfSnapshot> out;
  if (!file.is_group(parent)) return out;
  std::vector<std::pair<long long, std::string>> named;
  for (const auto& name : file.list_group(parent)) {
    const std::string group = (parent == "/" ? "" : parent) + "/" + name;
    if (!file.is_group(group) || !file.exists(group + "/position")) continue;
    long long key = 0;
    const auto res = std::from_chars(name.data(), name.data() + name.size(), key);
    if (res.ec != std::errc() || res.ptr != name.data() + name.size()) key = -1;  // non-numeric names first
    named.emplace_back(key, name);
  }
  std::sort(named.begin(), named.end());
  for (const auto& [key, name] : named) {
    XdmfSnapshot s;
    s.group = (parent == "/" ? "" : parent) + "/" + name;
    s.time_s = file.has_attribute(s.group, "time_s") ? file.read_attribute_double(s.group, "time_s") : 0.0;
    const auto shape = file.dataset_shape(s.group + "/position");
    s.count = shape.empty() ? 0 : static_cast<std::int64_t>(shape[0]);
    out.push_back(std::move(s));
  }
  return out;
}

std::string particle_series_xdmf(const std::string& h5_reference, std::span<const XdmfSnapshot> snapshots) {
  std::string x;
  x += "<?xml version=\"1.0\" ?>\n";
  x += "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  x += "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n";
  x += "  <Domain>\n";
  x += "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < snapshots.size(); ++k) {
    const XdmfSnapshot& s = snapshots[k];
    const std::string n = std::to_string(s.count);
    x += "      <Grid Name=\"snapshot_" + std::to_string(k) + "\" GridType=\"Uniform\">\n";
    x += "        <Time Value=\"" + json_number(s.time_s) + "\"/>\n";
    x += "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n +
         "\" NodesPerElement=\"1\">\n";
    x += "          " + data_item(n, "Int", h5_reference, s.group + "/vertex") + "\n";
    x += "        </Topology>\n";
    x += "        <Geometry GeometryType=\"XYZ\">\n";
    x += "          " + data_item(n + " 3", "Float", h5_reference, s.group + "/position") + "\n";
    x += "        </Geometry>\n";
    x += "        <Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n";
    x += "          " + data_item(n, "Float", h5_reference, s.group + "/radius") + "\n";
    x += "        </Attribute>\n";
    x += "        <Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n";
    x += "          " + data_item(n + " 3", "Float", h5_reference, s.group + "/velocity") + "\n";
    x += "        </Attribute>\n";
    x += "        <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">\n";
    x += "          " + data_item(n, "Int", h5_reference, s.group + "/id") + "\n";
    x += "        </Attribute>\n";
    x += "      </Grid>\n";
  }
  x += "    </Grid>\n";
  x += "  </Domain>\n";
  x += "</Xdmf>\n";
  return x;
}

void write_particle_series_xdmf(const std::string& xdmf_path, const std::string& h5_reference,
                                std::span<const XdmfSnapshot> snapshots) {
  write_file_atomic(xdmf_path, particle_series_xdmf(h5_reference, snapshots));
}

void write_particle_series_xdmf_for(const std::string& xdmf_path, const std::string& h5_path,
                                    const std::string& parent) {
  const auto snapshots = list_particle_snapshots(H5Reader(h5_path), parent);
  namespace fs = std::filesystem;
  const fs::path xdmf_dir = fs::absolute(fs::path(xdmf_path)).parent_path();
  const std::string reference = fs::absolute(fs::path(h5_path)).lexically_relative(xdmf_dir).generic_string();
  write_particle_series_xdmf(xdmf_path, reference, snapshots);
}

}  // namespace spreadsim
