// How a law written once decides. Each law and term (history_spring.hpp, adhesion.hpp, contact.hpp) is a
// template over one of two control policies and is instantiated both ways:
// - Branching, for the scalar loops (walls, Hertz-Mindlin and multi-material pairs): an `if`, only the side
//   taken is computed (the branches are well predicted; the select form computed in scalar code was +45 % on
//   the pair loop, benchmarks/README.md "Measured and not kept").
// - Selecting, for the SIMD lanes (contact_lanes.hpp): both sides computed, the result picked per lane, so
//   the loop over the lanes has no branch and the compiler vectorises it.
// The two give the same bits (tests/unit/test_contact_lanes.cpp, test_branch_free_laws.cpp): a select keeps
// the taken side's value unchanged, and the other side only costs time. What a decision may change is named
// in its call, so the selecting form knows what to pick:
//   x = C::when(cond, [&] { return a; }, [&] { return b; });      // a value: cond ? a : b
//   C::update(cond, [&](Vec3& f, SpringHistory& h) { ... }, out.f, hist.h);   // these change when cond
// A side of `when` returns a value and writes nothing; the body of `update` writes only its parameters
// (in the selecting form they are copies, picked back afterwards).
#pragma once
#include <type_traits>

#include "kernels/math/vec3.hpp"

namespace spreadsim {

// c ? a : b, the lanes' select for the scalar types (Vec3's is in vec3.hpp; a law's own state types have
// theirs beside them).
inline constexpr double select(bool c, double a, double b) { return c ? a : b; }
inline constexpr float select(bool c, float a, float b) { return c ? a : b; }
inline constexpr bool select(bool c, bool a, bool b) { return c ? a : b; }

// The real type a history's spring has, from its flag type: double for the scalar loops' bool and the double
// lanes, float for the mixed lanes (SelectingIn<float> below).
template <class Flag>
using RealOfFlag = std::conditional_t<std::is_same_v<Flag, float>, float, double>;

struct Branching {
  using Real = double;  // the arithmetic of the law (the scalar loops compute in double)
  using Flag = bool;    // how a history holds a yes/no (the stick flag)
  static constexpr bool test(bool f) { return f; }
  static constexpr bool flag(bool b) { return b; }
  template <class Then, class Else>
  static auto when(bool c, Then then, Else otherwise) {
    if (c) return then();
    return otherwise();
  }
  template <class Body, class... T>
  static void update(bool c, Body body, T&... x) {
    if (c) body(x...);
  }
};

// R: the lanes' arithmetic, double (Selecting: bitwise the scalar law) or float (SelectingFloat: the mixed
// lanes, numerics.pair_precision = "mixed").
template <class R>
struct SelectingIn {
  using Real = R;
  // A lane's yes/no is a real, 1 or 0, like every other lane quantity (a bool would be a byte among reals,
  // which the vectoriser does not take).
  using Flag = R;
  static constexpr bool test(R f) { return f != R(0); }
  static constexpr R flag(bool b) { return b ? R(1) : R(0); }
  template <class Then, class Else>
  static auto when(bool c, Then then, Else otherwise) {
    const auto a = then();
    const auto b = otherwise();
    return select(c, a, b);
  }
  template <class Body, class... T>
  static void update(bool c, Body body, T&... x) {
    [&](T... y) {  // copies
      body(y...);
      ((x = select(c, y, x)), ...);
    }(x...);
  }
};
using Selecting = SelectingIn<double>;
using SelectingFloat = SelectingIn<float>;

}  // namespace spreadsim
