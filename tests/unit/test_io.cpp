// Output writers: HDF5 round trips, the atomic commit, the JSON writer's escaping and number format, and the
// XDMF index loaded by a real reader (VTK's vtkXdmf3Reader from /usr/bin/python3).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/hash.hpp"
#include "runtime/io/atomic_file.hpp"
#include "runtime/io/h5file.hpp"
#include "runtime/io/json.hpp"
#include "runtime/io/xdmf.hpp"
#include "runtime/run/checkpoint.hpp"

using namespace spreadsim;
namespace fs = std::filesystem;

namespace {

// A fresh folder per test, removed afterwards.
class IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ =
        fs::temp_directory_path() / ("spreadsim_test_io_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST_F(IoTest, DatasetsAndAttributesRoundTrip) {
  const std::string p = path("result.h5");
  {
    H5File f = H5File::create(p);
    const std::vector<double> field = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};  // 2 x 3, row-major
    f.write_dataset("/field/packing_fraction", field, {2, 3});
    const std::vector<std::int64_t> ints = {std::numeric_limits<std::int64_t>::min(), -1, 0, 42,
                                            std::numeric_limits<std::int64_t>::max()};
    f.write_dataset("/particles/final/id", ints);
    const std::vector<std::uint64_t> big = {0, (1ull << 53) + 1, std::numeric_limits<std::uint64_t>::max()};
    f.write_dataset("/meta/u", big);
    std::vector<double> long_series(10000);
    for (std::size_t i = 0; i < long_series.size(); ++i)
      long_series[i] = std::sin(0.001 * static_cast<double>(i));
    f.write_dataset("/series/compressed", long_series, {}, H5WriteOptions{.chunk_rows = 0, .gzip_level = 6});
    f.write_dataset("/series/chunked", long_series, {5000, 2},
                    H5WriteOptions{.chunk_rows = 128, .gzip_level = 0});
    f.write_dataset("/empty", std::vector<double>{});
    f.write_dataset_vec3("/particles/final/position", std::vector<Vec3>{{1, 2, 3}, {4, 5, 6}});
    f.write_attribute_double("/summary", "packing_fraction_mean", 0.123456789012345678);
    f.write_attribute_int64("/summary", "steps", -9007199254740993LL);
    f.write_attribute_string("/summary", "scene", "name = \"roller\"\n# µm — UTF-8");
    f.write_attribute_string("/summary", "empty", "");
    f.write_attribute_double("/field/packing_fraction", "bin_size_m", 100e-6);
    f.write_attribute_double("/summary", "packing_fraction_mean", 0.5);  // replaced
    f.write_dataset("/meta/u", std::vector<std::uint64_t>{7});           // replaced
    EXPECT_TRUE(f.exists("/particles/final"));
    EXPECT_FALSE(f.exists("/particles/initial/id"));
    f.commit();
  }
  H5Reader r(p);
  EXPECT_EQ(r.dataset_shape("/field/packing_fraction"), (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(r.read_dataset_double("/field/packing_fraction"),
            (std::vector<double>{0.1, 0.2, 0.3, 0.4, 0.5, 0.6}));
  EXPECT_EQ(r.read_dataset_int64("/particles/final/id"),
            (std::vector<std::int64_t>{std::numeric_limits<std::int64_t>::min(), -1, 0, 42,
                                       std::numeric_limits<std::int64_t>::max()}));
  EXPECT_EQ(r.read_dataset_uint64("/meta/u"), (std::vector<std::uint64_t>{7}));
  const auto series = r.read_dataset_double("/series/compressed");
  ASSERT_EQ(series.size(), 10000u);
  EXPECT_EQ(series[1234], std::sin(0.001 * 1234));
  EXPECT_EQ(r.dataset_shape("/series/chunked"), (std::vector<std::size_t>{5000, 2}));
  EXPECT_EQ(r.read_dataset_double("/series/chunked"), series);
  EXPECT_TRUE(r.read_dataset_double("/empty").empty());
  EXPECT_EQ(r.read_dataset_double("/particles/final/position"), (std::vector<double>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(r.read_dataset_double("/particles/final/id")[3], 42.0);  // converted by HDF5
  EXPECT_EQ(r.read_attribute_double("/summary", "packing_fraction_mean"), 0.5);
  EXPECT_EQ(r.read_attribute_int64("/summary", "steps"), -9007199254740993LL);
  EXPECT_EQ(r.read_attribute_string("/summary", "scene"), "name = \"roller\"\n# µm — UTF-8");
  EXPECT_EQ(r.read_attribute_string("/summary", "empty"), "");
  EXPECT_EQ(r.read_attribute_double("/field/packing_fraction", "bin_size_m"), 100e-6);
  EXPECT_TRUE(r.is_group("/particles/final"));
  EXPECT_FALSE(r.is_group("/particles/final/id"));
  EXPECT_EQ(r.list_group("/particles/final"), (std::vector<std::string>{"id", "position"}));
  EXPECT_FALSE(r.has_attribute("/summary", "missing"));
  EXPECT_THROW(r.read_attribute_double("/summary", "missing"), std::runtime_error);
  EXPECT_THROW(r.read_dataset_double("/nope/x"), std::runtime_error);
  EXPECT_EQ(read_dataset_int64(p, "/particles/final/id")[3], 42);
}

TEST_F(IoTest, InvalidWritesThrow) {
  H5File f = H5File::create(path("bad.h5"));
  const std::vector<double> v = {1, 2, 3};
  EXPECT_THROW(f.write_dataset("/a", v, {2, 2}), std::invalid_argument);
  EXPECT_THROW(f.write_dataset("relative", v), std::invalid_argument);
  EXPECT_THROW(f.write_dataset("/a", v, {}, H5WriteOptions{.chunk_rows = 0, .gzip_level = 12}),
               std::invalid_argument);
  f.write_dataset("/ok", v);
  EXPECT_THROW(f.write_dataset("/ok/child", v), std::runtime_error);  // a dataset cannot hold children
  EXPECT_THROW(H5Reader(path("does_not_exist.h5")), std::runtime_error);
  EXPECT_THROW(H5File::create(path("no_such_dir/x.h5")), std::runtime_error);
}

TEST_F(IoTest, CommitIsAtomic) {
  const std::string p = path("out.h5");
  {
    H5File f = H5File::create(p);
    f.write_dataset("/x", std::vector<double>{1.0});
    EXPECT_FALSE(fs::exists(p)) << "PATH must not exist before commit";
    EXPECT_TRUE(fs::exists(p + ".tmp"));
    f.commit();
    EXPECT_TRUE(f.committed());
    EXPECT_TRUE(fs::exists(p));
    EXPECT_FALSE(fs::exists(p + ".tmp"));
    EXPECT_THROW(f.write_dataset("/y", std::vector<double>{2.0}), std::logic_error);
  }
  EXPECT_EQ(read_dataset_double(p, "/x"), std::vector<double>{1.0});
  // A writer destroyed without commit leaves no PATH, removes its tmp, and leaves an older PATH untouched.
  const std::string q = path("abandoned.h5");
  {
    H5File f = H5File::create(q);
    f.write_dataset("/x", std::vector<double>{3.0});
  }
  EXPECT_FALSE(fs::exists(q));
  EXPECT_FALSE(fs::exists(q + ".tmp"));
  {
    H5File f = H5File::create(p);
    f.write_dataset("/x", std::vector<double>{9.0});
    H5File moved = std::move(f);  // ownership moves; only one close/discard
  }
  EXPECT_EQ(read_dataset_double(p, "/x"), std::vector<double>{1.0});
  EXPECT_FALSE(fs::exists(p + ".tmp"));
}

TEST_F(IoTest, AtomicTextFile) {
  const std::string p = path("a.txt");
  write_file_atomic(p, "first");
  write_file_atomic(p, "second");
  EXPECT_EQ(slurp(p), "second");
  EXPECT_FALSE(fs::exists(p + ".tmp"));
  EXPECT_THROW(write_file_atomic(path("missing_dir/a.txt"), "x"), std::runtime_error);
  // The shared variant goes through PATH.tmp.<pid> and leaves no temporary file either.
  write_file_atomic_shared(p, "third");
  EXPECT_EQ(slurp(p), "third");
  EXPECT_FALSE(fs::exists(atomic_temporary_path(p, true)));
  EXPECT_NE(atomic_temporary_path(p, true), atomic_temporary_path(p));
  EXPECT_THROW(write_file_atomic_shared(path("missing_dir/a.txt"), "x"), std::runtime_error);
}

TEST(Hash, TheValuesOfTheCheckpointFormat) {
  // FNV-1a with the offset basis every stored checkpoint used (runtime/hash.hpp): the scene text's hash of a
  // checkpoint written before the hash had its own header must still match.
  EXPECT_EQ(scene_text_hash(""), 1469598103934665603ull);
  EXPECT_EQ(scene_text_hash("[powder]\ncount = 10\n"), 17158876303168894135ull);
  Fnv1a pieces;
  pieces.add("[powder]\n");
  pieces.add(std::string_view("count = 10\n"));
  EXPECT_EQ(pieces.value, 17158876303168894135ull);
}

TEST(Json, EscapingOfQuotesBackslashesAndControlCharacters) {
  EXPECT_EQ(json_dump(Json("a\"b\\c\n\t\r\b\f\x01\x1f/é")), "\"a\\\"b\\\\c\\n\\t\\r\\b\\f\\u0001\\u001f/é\"");
  EXPECT_EQ(json_dump(Json(std::string("nul\0x", 5))), "\"nul\\u0000x\"");  // an embedded NUL byte
  EXPECT_EQ(json_dump(Json("\x7f")), "\"\x7f\"");  // DEL is no control character in JSON
  // Bytes that are not UTF-8 become U+FFFD instead of an exception (a summary is always written).
  EXPECT_EQ(json_dump(Json("a\xff")), "\"a\xef\xbf\xbd\"");
  // Keys are escaped like values, and everything parses back to the bytes it came from.
  JsonObject o;
  const std::string nasty = "say \"hi\"\\\n\t\x02 é";
  o.set(nasty, nasty);
  EXPECT_EQ(o.str(false), "{\"say \\\"hi\\\"\\\\\\n\\t\\u0002 é\":\"say \\\"hi\\\"\\\\\\n\\t\\u0002 é\"}");
  EXPECT_EQ(Json::parse(o.str()).at(nasty), nasty);
}

TEST(Json, NumbersRoundTripAndNonFiniteIsNull) {
  EXPECT_EQ(json_number(std::nan("")), "null");
  EXPECT_EQ(json_number(std::numeric_limits<double>::infinity()), "null");
  EXPECT_EQ(json_number(-std::numeric_limits<double>::infinity()), "null");
  EXPECT_EQ(json_number(0.5), "0.5");
  EXPECT_EQ(json_number(0.1), "0.1");  // the shortest text that parses back to the same double
  EXPECT_EQ(json_number(2.0), "2.0");  // a double stays a double ("2" would read back as an integer)
  EXPECT_EQ(json_number(1e20), "1e+20");
  EXPECT_EQ(json_number(-0.0), "-0.0");
  // Every double comes back bitwise: through strtod and through the JSON reader.
  for (double v : {1.0 / 3.0, 0.1, 0.30000000000000004, 2.2250738585072014e-308, 5e-324,
                   1.7976931348623157e308, -123.456e-7, 0.0, 9007199254740993.0, 23.3e-6}) {
    EXPECT_EQ(std::strtod(json_number(v).c_str(), nullptr), v) << json_number(v);
    EXPECT_EQ(Json::parse(json_number(v)).get<double>(), v) << json_number(v);
  }
  EXPECT_TRUE(std::signbit(std::strtod(json_number(-0.0).c_str(), nullptr)));
}

TEST_F(IoTest, JsonLargeIntegersAndNullsComeBackExactly) {
  // 64-bit hashes and counts above 2^53 (where a double loses digits) are written and read as integers.
  const std::uint64_t hash = 0xcbf29ce484222325ull;  // 14695981039346656037
  JsonObject o;
  o.set("hash", hash);
  o.set("max", std::numeric_limits<std::uint64_t>::max());
  o.set("min", std::numeric_limits<std::int64_t>::min());
  o.set("odd_above_2_53", std::uint64_t{9007199254740993ull});
  o.set("nan", std::nan(""));
  o.set_null("none");
  EXPECT_EQ(o.str(false),
            "{\"hash\":14695981039346656037,\"max\":18446744073709551615,\"min\":-9223372036854775808,"
            "\"odd_above_2_53\":9007199254740993,\"nan\":null,\"none\":null}");
  const std::string p = path("ints.json");
  o.write(p);
  const Json back = read_json_file(p);
  EXPECT_EQ(back.at("hash").get<std::uint64_t>(), hash);
  EXPECT_EQ(back.at("max").get<std::uint64_t>(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(back.at("min").get<std::int64_t>(), std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(back.at("odd_above_2_53").get<std::uint64_t>(), 9007199254740993ull);
  EXPECT_TRUE(back.at("nan").is_null());  // NaN does not come back as a number
  EXPECT_TRUE(back.at("none").is_null());
  EXPECT_EQ(json_dump(back), o.str(false));  // read and written again: the same text (o holds NaN, back null)
}

TEST_F(IoTest, JsonNestedValuesKeepOrderAndRoundTrip) {
  Json j = Json::object();
  j["z_first"] = 1;
  j["grids"] = Json::array();
  Json g = Json::object();
  g["key"] = "a.b";
  g["values"] = std::vector<std::string>{"1", "\"two\""};
  j["grids"].push_back(g);
  j["empty"] = Json::object();
  j["deep"]["er"]["est"] = Json::array({1, 2.5, nullptr, "x"});
  EXPECT_EQ(json_dump(j),
            "{\"z_first\":1,\"grids\":[{\"key\":\"a.b\",\"values\":[\"1\",\"\\\"two\\\"\"]}],"
            "\"empty\":{},\"deep\":{\"er\":{\"est\":[1,2.5,null,\"x\"]}}}");
  EXPECT_EQ(json_dump(Json::parse(json_dump(j, 2))), json_dump(j));  // pretty text parses back to the same
  const std::string p = path("nested.json");
  write_file_atomic(p, json_dump(j, 2));
  const Json back = read_json_file(p);
  EXPECT_EQ(back, j);
  EXPECT_EQ(back.begin().key(), "z_first");  // insertion order, not sorted
  EXPECT_EQ(back.at("deep").at("er").at("est")[1].get<double>(), 2.5);
  // Unreadable or malformed files name themselves.
  write_file_atomic(path("bad.json"), "{\"a\": 1} x");
  try {
    read_json_file(path("bad.json"));
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_json_file(path("missing.json")), std::runtime_error);
  write_file_atomic(path("open.json"), "{\"a\": \"open");
  EXPECT_THROW(read_json_file(path("open.json")), std::runtime_error);
}

TEST_F(IoTest, JsonObjectFlatSummary) {
  JsonObject o;
  o.set("name", "roller \"A\"");
  o.set("packing_fraction_mean", 0.45);
  o.set("steps", std::int64_t{-3});
  o.set("particles", std::uint64_t{18446744073709551615ull});
  o.set("count", 42);  // int goes to the integer overload
  o.set("starved", false);
  o.set("wall_time_s", std::nan(""));
  o.set_array("d10_d50_d90_m", std::vector<double>{23.3e-6, 31.4e-6, 41.9e-6});
  o.set("packing_fraction_mean", 0.5);  // replaced in place
  EXPECT_EQ(o.size(), 8u);
  EXPECT_TRUE(o.contains("starved"));
  EXPECT_FALSE(o.contains("missing"));
  EXPECT_EQ(o.str(false),
            "{\"name\":\"roller \\\"A\\\"\",\"packing_fraction_mean\":0.5,\"steps\":-3,"
            "\"particles\":18446744073709551615,\"count\":42,\"starved\":false,\"wall_time_s\":null,"
            "\"d10_d50_d90_m\":[2.33e-05,3.14e-05,4.19e-05]}");
  JsonObject flat;
  flat.set("a", 1);
  flat.set("b", "x");
  EXPECT_EQ(flat.str(), "{\n  \"a\": 1,\n  \"b\": \"x\"\n}\n");  // the pretty layout: one key a line
  const std::string p = path("summary.json");
  o.write(p);
  EXPECT_EQ(slurp(p), o.str(true));
  EXPECT_EQ(JsonObject{}.str(false), "{}");
  // Cross-check with a real parser where one is at hand (Python's json module, strict about NaN).
  if (fs::exists("/usr/bin/python3")) {
    const std::string cmd =
        "/usr/bin/python3 -c \"import json,sys; d=json.load(open(sys.argv[1]), "
        "parse_constant=lambda c: sys.exit(3)); sys.exit(0 if d['particles']==2**64-1 and "
        "d['wall_time_s'] is None and d['name']=='roller \\\"A\\\"' else 4)\" " +
        p;
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
}

TEST_F(IoTest, XdmfSeriesLoadsInVtk) {
  // The reader: VTK's vtkXdmf3Reader from Debian's python3-paraview (python3-vtk9 9.1 lacks the Xdmf
  // modules).
  const int have_vtk = std::system(
      "/usr/bin/python3 -c 'import vtk; from vtkmodules.vtkIOXdmf3 import vtkXdmf3Reader' >/dev/null 2>&1");
  ASSERT_EQ(have_vtk, 0) << "VTK's XDMF reader is not importable from /usr/bin/python3: install it with "
                            "`apt-get install -y python3-paraview` (Debian's python3-vtk9 has no vtkIOXdmf3)";

  const std::string h5 = path("result.h5"), xdmf = path("result.xdmf");
  const std::vector<std::int64_t> counts = {5, 7, 9};
  {
    H5File f = H5File::create(h5);
    for (std::size_t k = 0; k < counts.size(); ++k) {
      const auto n = static_cast<std::size_t>(counts[k]);
      std::vector<Vec3> pos(n), vel(n);
      std::vector<double> rad(n);
      std::vector<std::int64_t> id(n);
      for (std::size_t i = 0; i < n; ++i) {
        pos[i] = {1e-4 * static_cast<double>(i), 2e-4, 1e-4 * static_cast<double>(k)};
        vel[i] = {0.0, 0.0, -0.01 * static_cast<double>(k)};
        rad[i] = 10e-6 + 1e-6 * static_cast<double>(i);
        id[i] = static_cast<std::int64_t>(100 + i);
      }
      write_particle_snapshot(f, "/snapshots/" + std::to_string(k), 1e-3 * static_cast<double>(k), pos, rad,
                              vel, id);
    }
    f.commit();
  }
  write_particle_series_xdmf_for(xdmf, h5);
  {
    H5Reader r(h5);
    const auto snaps = list_particle_snapshots(r);
    ASSERT_EQ(snaps.size(), 3u);
    EXPECT_EQ(snaps[2].group, "/snapshots/2");
    EXPECT_EQ(snaps[2].count, 9);
    EXPECT_EQ(snaps[1].time_s, 1e-3);
  }
  const std::string script = path("check_xdmf.py");
  std::ofstream(script) << R"PY(
import sys
from vtkmodules.vtkIOXdmf3 import vtkXdmf3Reader
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as SDDP
reader = vtkXdmf3Reader()
reader.SetFileName(sys.argv[1])
reader.UpdateInformation()
times = reader.GetOutputInformation(0).Get(SDDP.TIME_STEPS())
print("times", times)
if times is None or len(times) != 3:
    sys.exit(2)
for t, n in zip(times, [5, 7, 9]):
    reader.UpdateTimeStep(t)
    out = reader.GetOutputDataObject(0)
    print(t, out.GetClassName(), out.GetNumberOfPoints(), out.GetNumberOfCells())
    if out.GetNumberOfPoints() != n or out.GetNumberOfCells() != n:
        sys.exit(3)
    radius = out.GetPointData().GetArray("radius")
    velocity = out.GetPointData().GetArray("velocity")
    ids = out.GetPointData().GetArray("id")
    if radius is None or velocity is None or ids is None or velocity.GetNumberOfComponents() != 3:
        sys.exit(4)
    if abs(radius.GetValue(n - 1) - (10e-6 + 1e-6 * (n - 1))) > 1e-18 or ids.GetValue(n - 1) != 100 + n - 1:
        sys.exit(5)
    if abs(out.GetPoint(n - 1)[0] - 1e-4 * (n - 1)) > 1e-15:
        sys.exit(6)
sys.exit(0)
)PY";
  const std::string log = path("check_xdmf.log");
  const std::string cmd = "/usr/bin/python3 " + script + " " + xdmf + " > " + log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << "vtkXdmf3Reader check failed:\n" << slurp(log) << "\nXDMF:\n" << slurp(xdmf);
}
