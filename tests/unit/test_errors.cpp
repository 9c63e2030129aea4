// The error hierarchy (runtime/errors.hpp) and its mapping at the boundaries: bad input is exit 2, a
// numerical failure exit 3, internal misuse (a bug) exit 5 with a message saying so, never exit 2.
#include <gtest/gtest.h>

#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/engine/device.hpp"
#include "runtime/errors.hpp"
#include "runtime/run/checkpoint.hpp"
#include "runtime/scene/scene_parser.hpp"
#include "runtime/scene/units.hpp"

using namespace spreadsim;

namespace {
// What a boundary sees: the exception a call threw, as a std::exception.
template <class F>
std::string kind_and_code(F&& f, int* code, std::string* message) {
  try {
    f();
  } catch (const std::exception& e) {
    *code = exit_code(error_kind(e));
    *message = error_message(e);
    return "thrown";
  }
  return "nothing thrown";
}
}  // namespace

TEST(Errors, InternalMisuseOfTheDeviceIsABugNotBadInput) {
  Device dev(1);
  std::vector<std::uint64_t> keys(4);
  std::vector<std::uint32_t> values(3);
  int code = 0;
  std::string message;
  ASSERT_EQ(kind_and_code([&] { dev.sort_pairs(keys, values); }, &code, &message), "thrown");
  EXPECT_NE(code, kExitBadInput);
  EXPECT_EQ(code, kExitInternal);
  EXPECT_EQ(message.rfind("internal error (a bug in spreadsim", 0), 0u) << message;
  std::vector<std::uint32_t> in(5), out(4);
  ASSERT_EQ(kind_and_code([&] { dev.exclusive_scan(in, out); }, &code, &message), "thrown");
  EXPECT_EQ(code, kExitInternal);
}

TEST(Errors, BadInputIsExitTwo) {
  int code = 0;
  std::string message;
  ASSERT_EQ(kind_and_code([] { parse_scene_string("[powder]\ncount = -1\n", "bad.toml"); }, &code, &message),
            "thrown");
  EXPECT_EQ(code, kExitBadInput) << message;
  EXPECT_NE(message.find("bad.toml"), std::string::npos) << message;
  ASSERT_EQ(kind_and_code([] { Device d(100000); }, &code, &message), "thrown");  // a thread count is input
  EXPECT_EQ(code, kExitBadInput) << message;
  EXPECT_EQ(error_kind(CheckpointError("foreign")), ErrorKind::Input);
  EXPECT_EQ(error_kind(UnitError("bad unit")), ErrorKind::Input);
  EXPECT_EQ(error_kind(SceneError("x.toml:1:1: error")), ErrorKind::Input);
}

TEST(Errors, EveryKindHasItsOwnCode) {
  EXPECT_EQ(exit_code(error_kind(NumericalFailure("NaN"))), kExitNumerical);
  EXPECT_EQ(exit_code(error_kind(std::invalid_argument("a precondition"))), kExitInternal);
  EXPECT_EQ(exit_code(error_kind(std::logic_error("a precondition"))), kExitInternal);
  EXPECT_EQ(exit_code(error_kind(std::runtime_error("disk full"))), kExitOther);
  EXPECT_EQ(exit_code(error_kind(std::bad_alloc())), kExitOther);
  EXPECT_EQ(error_message(std::runtime_error("disk full")), "disk full");
  EXPECT_EQ(error_message(InputError("bad")), "bad");
}
