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
#include "kernels/math/vec3.hpp"

namespace spreadsim {

// c ? a : b, the lanes' select for the scalar types (Vec3's is in vec3.hpp; a law's own state types have
// theirs beside them).
inline constexpr double select(bool c, double a, double b) { return c ? a : b; }
inline constexpr bool select(bool c, bool a, bool b) { return c ? a : b; }

struct Branching {
  using Flag = bool;  // how a history holds a yes/no (the stick flag)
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

struct Selecting {
  // A lane's yes/no is a double, 1 or 0, like every other lane quantity (a bool would be a byte among
  // doubles, which the vectoriser does not take).
  using Flag = double;
  static constexpr bool test(double f) { return f != 0.0; }
  static constexpr double flag(bool b) { return b ? 1.0 : 0.0; }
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

}  // namespace spreadsim
