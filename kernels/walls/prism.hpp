// Particle-wall contact geometry for prisms extruded along the periodic y axis (physics.md section 5).
// Everything here works in a body's own frame, in the x-z plane (a prism is the same in every y-slice):
// the runtime maps the particle centre into the body frame (to_body), calls one of the *_contacts functions
// and maps the result back (to_world). Pure, allocation-free, noexcept.
//
// Contact convention (the same for every primitive):
//   point_m : the closest surface point x_c (body frame)
//   normal  : unit n from the particle centre towards x_c. The normal force on the particle is F_n n with F_n
//   < 0
//             (repulsive), so the particle is pushed along -n, out of the wall. Lever arm r_iw = (r + g) n =
//             x_c - x_i.
//   gap_m   : g = (signed distance of the centre from the surface) - r, negative when overlapping. A centre
//   inside
//             a closed body has a negative signed distance, so g < -r there and n = -(outward normal of the
//             nearest face): deep penetration pushes out along that face's normal, never NaN.
// Polygons: vertices counter-clockwise (xz.hpp); segment s joins vertex s and vertex s+1 (mod n when closed).
// A closed polygon is a solid body (one-sided faces, an inside); an open chain (closed = false, e.g. a single
// segment) is a two-sided thin wall with no inside.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <new>
#include <numbers>
#include <span>

#include "kernels/walls/xz.hpp"

namespace spreadsim::walls {

enum class Feature : std::uint8_t {
  Face,    // interior of a segment (a face of the prism)
  Vertex,  // end of a segment (an edge of the prism)
  Inside,  // centre inside a closed polygon: pushed out along the nearest face's normal
};

struct Contact {
  XZ point_m;          // closest surface point, body frame
  XZ normal;           // unit, from the particle centre towards point_m
  double gap_m = 0.0;  // signed distance minus radius (< 0: overlap)
  int element = -1;    // Face, Inside: segment index; Vertex: vertex index
  Feature feature = Feature::Face;
};

inline constexpr int kMaxWallContacts = 4;

// At most kMaxWallContacts distinct touching points of one (particle, body) pair.
struct Contacts {
  std::array<Contact, kMaxWallContacts> items{};
  int count = 0;
  bool truncated = false;  // more candidates than fit: the ones with the smallest gaps were kept
};

namespace detail {

inline void push_deepest(Contacts& out, const Contact& c) noexcept {
  if (out.count < kMaxWallContacts) {
    out.items[out.count++] = c;
    return;
  }
  out.truncated = true;
  int worst = 0;
  for (int k = 1; k < kMaxWallContacts; ++k)
    if (out.items[k].gap_m > out.items[worst].gap_m) worst = k;
  if (c.gap_m < out.items[worst].gap_m) out.items[worst] = c;
}

// i mod n in [0, n) (n > 0), without an integer division for the indices a polygon walk meets (within one
// turn either side): a division cost more than the rest of a roller facet's index arithmetic.
inline int wrap_index(int i, int n) noexcept {
  if (i >= 0 && i < n) return i;
  if (i < 0 && i >= -n) return i + n;
  if (i >= n && i < 2 * n) return i - n;
  return (i % n + n) % n;
}

// atan(t) for 0 <= t <= 1 within 2e-5 (Abramowitz and Stegun 4.4.49; measured 1.15e-5 with these digits).
inline double atan_unit(double t) noexcept {
  const double t2 = t * t;
  return t * (0.9998660 + t2 * (-0.3302995 + t2 * (0.1801410 + t2 * (-0.0851330 + t2 * 0.0208351))));
}

// floor((atan2(c.z, c.x) + pi/2) / ext) for c != 0, the sector index of a regular polygon, without atan2
// where it can: the angle from atan_unit is within 2e-5 of atan2's, so when the whole interval +- 1e-4 about
// it falls in one sector, atan2's angle does too (the roundings of + and / are monotone). Near a sector's
// edge or the branch cut at +- pi, atan2 decides. (atan2 was a sixth of a roller facet's search.)
inline int polar_sector(XZ c, double ext) noexcept {
  constexpr double kPi = std::numbers::pi, kMargin = 1e-4;
  const double ax = std::abs(c.x), az = std::abs(c.z);
  const bool steep = az > ax;
  double a = atan_unit(steep ? ax / az : az / ax);
  if (steep) a = 0.5 * kPi - a;
  if (c.x < 0.0) a = kPi - a;
  if (c.z < 0.0) a = -a;
  if (std::abs(a) < kPi - 2.0 * kMargin) {
    const double lo = std::floor((a - kMargin + 0.5 * kPi) / ext),
                 hi = std::floor((a + kMargin + 0.5 * kPi) / ext);
    if (lo == hi) return static_cast<int>(lo);
  }
  return static_cast<int>(std::floor((std::atan2(c.z, c.x) + 0.5 * kPi) / ext));
}

inline XZ unit_outward(XZ a, XZ b) noexcept {
  const XZ m = right_normal(b - a);
  const double l = norm(m);
  return l > 0.0 ? (1.0 / l) * m : XZ{0.0, -1.0};  // a zero-length segment: any fixed direction
}

}  // namespace detail

// Closest point of the segment [a, b] to p. t is the segment parameter, clamped to [0, 1]; a clamped end
// returns the vertex exactly (bit-identical for both segments that share it, which the duplicate test relies
// on).
struct SegmentPoint {
  XZ point;
  double t = 0.0;
};

inline SegmentPoint closest_on_segment(XZ a, XZ b, XZ p) noexcept {
  const XZ e = b - a;
  const double l2 = norm2(e);
  const double t = l2 > 0.0 ? dot(p - a, e) / l2 : 0.0;
  if (t <= 0.0) return {a, 0.0};
  if (t >= 1.0) return {b, 1.0};
  return {a + t * e, t};
}

// Even-odd point-in-polygon test (half-open rule, so a point is never counted on both sides of a shared
// edge).
inline bool inside_polygon(std::span<const XZ> v, XZ p) noexcept {
  bool inside = false;
  const std::size_t n = v.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const XZ a = v[j], b = v[i];
    if ((a.z > p.z) != (b.z > p.z)) {
      const double x_cross = a.x + (p.z - a.z) * (b.x - a.x) / (b.z - a.z);
      if (p.x < x_cross) inside = !inside;
    }
  }
  return inside;
}

// The Inside contact of a centre inside the closed polygon v (caller has checked): the nearest segment.
inline Contact polygon_inside_contact(std::span<const XZ> v, XZ c, double r) noexcept {
  const int n = static_cast<int>(v.size());
  int best = 0;
  double best_d2 = 0.0;
  XZ best_p;
  for (int s = 0; s < n; ++s) {
    const SegmentPoint sp = closest_on_segment(v[s], v[(s + 1) % n], c);
    const double d2 = norm2(sp.point - c);
    if (s == 0 || d2 < best_d2) {
      best = s;
      best_d2 = d2;
      best_p = sp.point;
    }
  }
  const XZ m = detail::unit_outward(v[best], v[(best + 1) % n]);
  return {best_p, -m, -std::sqrt(best_d2) - r, best, Feature::Inside};
}

// The outside part of polygon_contacts, over the segments first, first + 1, ..., first + count - 1 only (mod
// the segment count for a closed polygon, clipped for an open chain). For a caller that knows the centre is
// outside a closed polygon and which segments can be within reach (regular_polygon_contacts); the answer
// equals polygon_contacts' when the window holds every segment within reach. polygon_contacts_window_if: the
// same, but segments s with skip(s) true are not visited (a caller's proof that they hold no point within
// reach: the answer is then unchanged).
// `normals` (optional): the segments' outward unit normals as outward_normals fills them, for a body whose
// vertices do not move in its frame; empty: computed on the spot (bitwise the same values).
template <class Skip>
inline Contacts polygon_contacts_window_if(std::span<const XZ> v, bool closed, XZ c, double r,
                                           double max_gap_m, int first, int count, Skip&& skip,
                                           std::span<const XZ> normals = {}) noexcept;

inline Contacts polygon_contacts_window(std::span<const XZ> v, bool closed, XZ c, double r, double max_gap_m,
                                        int first, int count, std::span<const XZ> normals = {}) noexcept {
  return polygon_contacts_window_if(
      v, closed, c, r, max_gap_m, first, count, [](int) { return false; }, normals);
}

// The outward unit normal of every segment (segment s: vertex s to vertex s + 1, wrapping when closed), the
// values polygon_contacts computes per call: out.size() must be the segment count (n, or n - 1 when open).
inline void outward_normals(std::span<const XZ> v, bool closed, std::span<XZ> out) noexcept {
  const std::size_t n = v.size();
  for (std::size_t s = 0; s < out.size(); ++s)
    out[s] = detail::unit_outward(v[s], v[closed && s + 1 == n ? 0 : s + 1]);
}

template <class Skip>
inline Contacts polygon_contacts_window_if(std::span<const XZ> v, bool closed, XZ c, double r,
                                           double max_gap_m, int first, int count, Skip&& skip,
                                           std::span<const XZ> normals) noexcept {
  Contacts out;
  const int n = static_cast<int>(v.size());
  if (n < 2 || (closed && n < 3)) return out;
  const int n_seg = closed ? n : n - 1;
  auto vid = [&](int i) { return closed ? detail::wrap_index(i, n) : i; };
  // vid(s + 1) for a segment s in [0, n_seg): no integer division
  auto next = [&](int s) { return closed && s + 1 == n ? 0 : s + 1; };
  const bool have_normals = static_cast<int>(normals.size()) == n_seg;
  auto outward = [&](int s) { return have_normals ? normals[s] : detail::unit_outward(v[s], v[next(s)]); };
  if (count > n_seg) count = n_seg;
  if (!closed) {  // an open chain does not wrap
    if (first < 0) {
      count += first;
      first = 0;
    }
    if (first + count > n_seg) count = n_seg - first;
  }

  // Candidates: at most one per segment within reach. A particle touches few segments; overflow only sets the
  // flag.
  const double eps = 1e-9 * r;  // rounding tolerance of the side tests, far below any physical length
  constexpr int kMaxCandidates = 16;
  // Uninitialised storage (only the first n_cand are read): zeroing 16 contacts cost more than the search.
  alignas(Contact) unsigned char cand_bytes[kMaxCandidates * sizeof(Contact)];
  Contact* const cand = reinterpret_cast<Contact*>(cand_bytes);
  int n_cand = 0;
  bool overflow = false;
  int s = closed ? detail::wrap_index(first, n_seg) : first;
  for (int i_seg = 0; i_seg < count; ++i_seg, s = closed && s + 1 == n_seg ? 0 : s + 1) {
    if (skip(s)) continue;
    const XZ a = v[s], b = v[next(s)];
    const SegmentPoint sp = closest_on_segment(a, b, c);
    const XZ m = outward(s);
    Contact k;
    if (sp.t > 0.0 && sp.t < 1.0) {
      // Face: the exact perpendicular distance; n is the face normal, towards the face from the centre's
      // side. A closed body's centre is outside here: a face seen from behind (beyond rounding) is skipped,
      // one a hair behind (a centre on the face, rounded either way) counts as in front.
      double side = dot(c - a, m);
      if (closed) {
        if (side < -eps) continue;
        side = std::max(side, 0.0);
      }
      const double dist = side >= 0.0 ? side : -side;
      if (dist - r >= max_gap_m) continue;
      k = {sp.point, side >= 0.0 ? -m : m, dist - r, s, Feature::Face};
    } else {
      const int iv = sp.t <= 0.0 ? s : next(s);
      const XZ d = sp.point - c;
      const double dist = norm(d);
      if (dist - r >= max_gap_m) continue;
      // The neighbour segments of vertex iv (for the back test and a centre sitting exactly on the vertex).
      const bool has_prev = closed || iv > 0, has_next = closed || iv < n - 1;
      const XZ m_prev = has_prev ? outward(vid(iv - 1)) : m;
      const XZ m_next = has_next ? outward(iv) : m;
      if (closed && dot(c - sp.point, m_prev) < -eps && dot(c - sp.point, m_next) < -eps) continue;
      XZ nrm;
      if (dist > 1e-9 * r) {
        nrm = (1.0 / dist) * d;
      } else {  // centre on the vertex: push out along the bisector of the two faces
        const XZ bis = m_prev + m_next;
        const double lb = norm(bis);
        nrm = lb > 0.0 ? (-1.0 / lb) * bis : -m;
      }
      k = {sp.point, nrm, dist - r, iv, Feature::Vertex};
    }
    if (n_cand < kMaxCandidates) {
      new (&cand[n_cand++]) Contact(k);
    } else {
      overflow = true;
    }
  }

  for (int i = 0; i < n_cand; ++i) {
    const Contact& k = cand[i];
    if (k.feature == Feature::Vertex) {
      bool drop = false;
      for (int j = 0; j < n_cand && !drop; ++j) {
        const Contact& f = cand[j];
        if (f.feature == Feature::Face) {
          if (k.element == f.element || k.element == vid(f.element + 1)) drop = true;
          // contact circle radius^2 (> 0 iff overlap)
          const double a2 = r * r - (r + f.gap_m) * (r + f.gap_m);
          if (f.gap_m < 0.0 && norm2(k.point_m - f.point_m) < a2) drop = true;
        } else if (j < i && f.element == k.element) {
          drop = true;  // the shared vertex, already reported by the previous segment
        }
      }
      if (drop) continue;
    }
    detail::push_deepest(out, k);
  }
  out.truncated = out.truncated || overflow;
  return out;
}

// Contacts of a sphere (centre c in the body frame, radius r) with a polygon prism. Reports every distinct
// touching point with gap < max_gap_m (0: contacts only; g_cut: also the adhesion range). The rule of
// physics.md section 5:
//  - each segment gives its closest point, a Face (interior) or a Vertex (clamped end);
//  - a Vertex is dropped if it lies within the contact circle (radius sqrt(r^2 - (r + g)^2)) of a Face
//  contact, or
//    if it is an end of a segment that reports a Face: the same surface, already counted. (For g < 0 both
//    tests agree; the second also keeps an adhesion-range sphere next to a vertex from counting the surface
//    twice, so the summed force stays continuous when the closest point moves from a face through the vertex
//    to the next face.)
//  - a vertex reported by both of its segments is kept once;
//  - closed polygon, centre outside: faces seen from behind (centre behind the face's line) and vertices
//  behind both
//    of their faces are not distinct touching points and are skipped;
//  - closed polygon, centre inside: one Inside contact with the nearest segment (lowest index on ties).
inline Contacts polygon_contacts(std::span<const XZ> v, bool closed, XZ c, double r, double max_gap_m = 0.0,
                                 std::span<const XZ> normals = {}) noexcept {
  const int n = static_cast<int>(v.size());
  if (n < 2 || (closed && n < 3)) return {};
  if (closed && inside_polygon(v, c)) {
    const Contact k = polygon_inside_contact(v, c, r);
    // A centre on the boundary (within rounding; the crossing test may call it either way) takes the outside
    // path, so it is pushed out along the face normal or a vertex's bisector whichever way it rounded.
    if (k.gap_m + r < -1e-9 * r) {
      Contacts out;
      out.items[0] = k;
      out.count = 1;
      return out;
    }
  }
  return polygon_contacts_window(v, closed, c, r, max_gap_m, 0, closed ? n : n - 1, normals);
}

// A regular N-gon as built by fill_regular_polygon (builders.hpp: vertex k at polar angle -pi/2 + 2 pi k/N on
// the circle of radius circumradius_m about the body origin). The same answer as polygon_contacts, but it
// visits only the few segments whose sector can hold a point within reach, instead of all N (125 for the
// roller). Falls back to polygon_contacts for a centre behind its nearest face (inside: deep penetration) or
// a sphere as large as the polygon.
inline Contacts regular_polygon_contacts(std::span<const XZ> v, double circumradius_m, XZ c, double r,
                                         double max_gap_m = 0.0, std::span<const XZ> normals = {}) noexcept {
  const int n = static_cast<int>(v.size());
  if (n < 3) return {};
  const double d = norm(c);
  const double reach = r + max_gap_m;
  if (d - circumradius_m >= reach) return {};  // every polygon point is at least d - R away
  if (reach <= 0.0 || reach >= d) return polygon_contacts(v, true, c, r, max_gap_m, normals);
  const double ext = 2.0 * std::numbers::pi / n;
  // the segment whose sector holds the centre (give or take one, by rounding)
  const int k0 = detail::wrap_index(detail::polar_sector(c, ext), n);
  const XZ m0 =
      static_cast<int>(normals.size()) == n ? normals[k0] : detail::unit_outward(v[k0], v[(k0 + 1) % n]);
  if (dot(c - v[k0], m0) < 0.0) return polygon_contacts(v, true, c, r, max_gap_m, normals);
  // Points within reach of c lie within asin(reach/d) of its polar angle; one segment extra for rounding.
  // asin(q) lies in [q, q + q^3 / 4] for q <= 1/2 (its series q + q^3/6 + 3 q^5/40 + ... stays below), far
  // beyond rounding for q >= 1e-6: when both bounds give the same window, so does asin (the roundings are
  // monotone), and asin is not called (it was a sixth of a roller facet's search).
  const double q = reach / d;
  const double w_lo = std::ceil(q / ext), w_hi = std::ceil((q + 0.25 * (q * q * q)) / ext);
  const int w =
      static_cast<int>(q >= 1e-6 && q <= 0.5 && w_lo == w_hi ? w_lo : std::ceil(std::asin(q) / ext)) + 1;
  if (2 * w + 1 >= n) return polygon_contacts(v, true, c, r, max_gap_m, normals);
  return polygon_contacts_window(v, true, c, r, max_gap_m, k0 - w, 2 * w + 1, normals);
}

// A single two-sided segment [a, b] (a thin wall).
inline Contacts segment_contacts(XZ a, XZ b, XZ c, double r, double max_gap_m = 0.0) noexcept {
  const std::array<XZ, 2> v{a, b};
  return polygon_contacts(std::span<const XZ>(v), false, c, r, max_gap_m);
}

// An exact cylinder of radius R about the body origin (the exact roller). Inside it pushes out radially; a
// centre exactly on the axis is pushed down (-z), a fixed choice.
inline Contacts cylinder_contacts(double cylinder_radius_m, XZ c, double r, double max_gap_m = 0.0) noexcept {
  Contacts out;
  const double d = norm(c);
  const XZ u = d > 0.0 ? (1.0 / d) * c : XZ{0.0, -1.0};  // outward surface normal below the centre
  const double g = d - cylinder_radius_m - r;
  if (g >= max_gap_m) return out;
  out.items[0] = {cylinder_radius_m * u, -u, g, 0, Feature::Face};
  out.count = 1;
  return out;
}

// A one-sided half-plane: the solid lies behind the line through p0 with outward normal m (the substrate:
// p0 = (0, z_substrate), m = (0, 1)). A centre below the surface is pushed back out along m.
inline Contacts halfplane_contacts(XZ p0, XZ outward_normal, XZ c, double r,
                                   double max_gap_m = 0.0) noexcept {
  Contacts out;
  const double l = norm(outward_normal);
  const XZ m = l > 0.0 ? (1.0 / l) * outward_normal : XZ{0.0, 1.0};
  const double s = dot(c - p0, m);
  const double g = s - r;
  if (g >= max_gap_m) return out;
  out.items[0] = {c - s * m, -m, g, 0, Feature::Face};
  out.count = 1;
  return out;
}

// One wall shape, as the runtime stores it; shape_contacts dispatches on the kind (one wall loop for all
// shapes).
enum class ShapeKind : std::uint8_t { Polygon, RegularPolygon, Cylinder, HalfPlane };

struct ShapeView {
  ShapeKind kind = ShapeKind::Polygon;
  std::span<const XZ> vertices;  // Polygon: counter-clockwise, body frame
  std::span<const XZ> normals;   // optional: the segments' outward normals (outward_normals) of a rigid shape
  bool closed = true;            // Polygon: solid body (true) or open two-sided chain (false)
  double radius_m = 0.0;      // Cylinder radius; RegularPolygon circumradius (vertices: fill_regular_polygon)
  XZ plane_point;             // HalfPlane
  XZ plane_normal{0.0, 1.0};  // HalfPlane: outward
  // Polygon: radius of a circle about bound_centre holding all vertices (0: none)
  double bound_radius_m = 0.0;
  XZ bound_centre;
};

inline Contacts shape_contacts(const ShapeView& s, XZ c, double r, double max_gap_m = 0.0) noexcept {
  switch (s.kind) {
    case ShapeKind::RegularPolygon:
      return regular_polygon_contacts(s.vertices, s.radius_m, c, r, max_gap_m, s.normals);
    case ShapeKind::Cylinder:
      return cylinder_contacts(s.radius_m, c, r, max_gap_m);
    case ShapeKind::HalfPlane:
      return halfplane_contacts(s.plane_point, s.plane_normal, c, r, max_gap_m);
    case ShapeKind::Polygon:
      break;
  }
  // Cheap reject: the whole polygon lies within the bounding circle, so a sphere out of its reach touches
  // nothing.
  if (s.bound_radius_m > 0.0 && norm(c - s.bound_centre) - s.bound_radius_m - r >= max_gap_m) return {};
  return polygon_contacts(s.vertices, s.closed, c, r, max_gap_m, s.normals);
}

// Whether a closed polygon is an axis-aligned rectangle in the vertex order of box_polygon / blade_polygon
// (builders.hpp): v0 = lo, v1 = (hi.x, lo.z), v2 = hi, v3 = (lo.x, hi.z), lo < hi.
inline bool is_axis_aligned_box(std::span<const XZ> v, bool closed) noexcept {
  return closed && v.size() == 4 && v[0].x < v[1].x && v[0].z < v[3].z && v[1].z == v[0].z &&
         v[2].x == v[1].x && v[2].z == v[3].z && v[3].x == v[0].x;
}

// The fast path for an axis-aligned box (is_axis_aligned_box(s.vertices, s.closed)): bitwise the answer of
// shape_contacts(s, ...). A centre outside the box in x or z is outside the polygon (the even-odd test cannot
// say otherwise there), so the point-in-polygon test is skipped, and so are the segments whose distance from
// the centre (exact for an axis-aligned segment) is clearly beyond r + max_gap: they give no candidate. The
// segments that remain take polygon_contacts' own arithmetic. A centre inside or on the box takes the general
// path.
inline Contacts box_contacts(const ShapeView& s, XZ c, double r, double max_gap_m = 0.0) noexcept {
  if (s.bound_radius_m > 0.0 && norm(c - s.bound_centre) - s.bound_radius_m - r >= max_gap_m) return {};
  const std::span<const XZ> v = s.vertices;
  const XZ lo = v[0], hi = v[2];
  if (!(c.x < lo.x || c.x > hi.x || c.z < lo.z || c.z > hi.z) || !(r + max_gap_m > 0.0))
    return polygon_contacts(v, true, c, r, max_gap_m, s.normals);
  // a margin far above rounding: skip only the clearly far
  const double reach = (r + max_gap_m) * (1.0 + 1e-6);
  const double reach2 = reach * reach;
  const double dx_out = std::max({lo.x - c.x, 0.0, c.x - hi.x}),
               dz_out = std::max({lo.z - c.z, 0.0, c.z - hi.z});
  const double d_lo_z = c.z - lo.z, d_hi_x = c.x - hi.x, d_hi_z = c.z - hi.z, d_lo_x = c.x - lo.x;
  const double far[4] = {dx_out * dx_out + d_lo_z * d_lo_z, d_hi_x * d_hi_x + dz_out * dz_out,
                         dx_out * dx_out + d_hi_z * d_hi_z, d_lo_x * d_lo_x + dz_out * dz_out};
  return polygon_contacts_window_if(
      v, true, c, r, max_gap_m, 0, 4, [&](int seg) { return far[seg] >= reach2; }, s.normals);
}

// Frames: a body point p maps to the world as x = C + rotate_y(p, alpha); C is the body origin in the world.
inline XZ to_body(XZ x_world, XZ centre_world, double alpha_rad) noexcept {
  return rotate_y(x_world - centre_world, -alpha_rad);
}
inline Contact to_world(const Contact& k, XZ centre_world, double alpha_rad) noexcept {
  Contact w = k;
  w.point_m = centre_world + rotate_y(k.point_m, alpha_rad);
  w.normal = rotate_y(k.normal, alpha_rad);
  return w;
}
// The same with the rotations precomputed: to_body_with(x, C, rot_y(-alpha)), to_world_with(k, C,
// rot_y(alpha)).
inline XZ to_body_with(XZ x_world, XZ centre_world, RotY minus_alpha) noexcept {
  return rotate(x_world - centre_world, minus_alpha);
}
inline Contact to_world_with(const Contact& k, XZ centre_world, RotY alpha) noexcept {
  Contact w = k;
  w.point_m = centre_world + rotate(k.point_m, alpha);
  w.normal = rotate(k.normal, alpha);
  return w;
}

}  // namespace spreadsim::walls
