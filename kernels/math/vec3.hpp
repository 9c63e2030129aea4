// A tiny 3-vector for kernels: plain value type, no dependencies. Vec3 (double) everywhere; the pair law's
// mixed-precision SIMD lanes (numerics.pair_precision = "mixed", kernels/laws/contact_lanes.hpp) instantiate
// the same laws with BasicVec3<float>. A scalar operand converts to the vector's type (std::type_identity_t:
// it takes no part in the deduction), so 0.5 * v stays in v's precision.
#pragma once
#include <cmath>
#include <type_traits>

namespace spreadsim {

template <class R>
struct BasicVec3 {
  R x = R(0), y = R(0), z = R(0);
};
using Vec3 = BasicVec3<double>;

template <class R>
inline constexpr BasicVec3<R> operator+(BasicVec3<R> a, BasicVec3<R> b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class R>
inline constexpr BasicVec3<R> operator-(BasicVec3<R> a, BasicVec3<R> b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class R>
inline constexpr BasicVec3<R> operator-(BasicVec3<R> a) {
  return {-a.x, -a.y, -a.z};
}
template <class R>
inline constexpr BasicVec3<R> operator*(std::type_identity_t<R> s, BasicVec3<R> a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class R>
inline constexpr BasicVec3<R> operator*(BasicVec3<R> a, std::type_identity_t<R> s) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class R>
inline constexpr BasicVec3<R>& operator+=(BasicVec3<R>& a, BasicVec3<R> b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
template <class R>
inline constexpr BasicVec3<R>& operator-=(BasicVec3<R>& a, BasicVec3<R> b) {
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
template <class R>
inline constexpr R dot(BasicVec3<R> a, BasicVec3<R> b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class R>
inline constexpr BasicVec3<R> cross(BasicVec3<R> a, BasicVec3<R> b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class R>
inline R norm(BasicVec3<R> a) {
  return std::sqrt(dot(a, a));
}
template <class R>
inline constexpr R norm2(BasicVec3<R> a) {
  return dot(a, a);
}
// c ? a : b per component. In a vectorised loop this is a blend; the laws' selecting control policy
// (kernels/laws/control.hpp, the SIMD lanes of kernels/laws/contact_lanes.hpp) computes both sides and picks.
template <class R>
inline constexpr BasicVec3<R> select(bool c, BasicVec3<R> a, BasicVec3<R> b) {
  return {c ? a.x : b.x, c ? a.y : b.y, c ? a.z : b.z};
}
template <class R>
inline bool is_finite(BasicVec3<R> a) {
  return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
}
// The same vector in another precision (the mixed lanes' packing and write-back).
template <class To, class From>
inline constexpr BasicVec3<To> vec3_as(BasicVec3<From> a) {
  return {static_cast<To>(a.x), static_cast<To>(a.y), static_cast<To>(a.z)};
}

}  // namespace spreadsim
