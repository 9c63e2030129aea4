#include "runtime/scene/scene_parser.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <unordered_map>

#include "kernels/walls/kinematics.hpp"
#include "runtime/scene/key_reader.hpp"
#include "runtime/scene/packing_params.hpp"
#include "runtime/scene/tool_kinds.hpp"
#include "runtime/scene/units.hpp"

namespace spreadsim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

using keys::fmt;
using keys::with_unit;

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// The closest candidate within a few edits, or "".
std::string suggestion(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  return best_d <= limit ? best : std::string();
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    default:
      return "a date/time";
  }
}

class Context {
 public:
  std::string source;
  std::unordered_map<const toml::node*, std::string> override_of;  // nodes an override created -> its text
  std::map<std::string, std::string> where_key;                    // key path -> location, for cross-checks

  std::string where(const toml::node* n, const std::string& fallback) const {
    if (n) {
      if (auto it = override_of.find(n); it != override_of.end()) return "override '" + it->second + "'";
      const toml::source_region& r = n->source();
      if (r.begin.line > 0) return position(r.begin);
    }
    return fallback;
  }
  std::string position(const toml::source_position& p) const {
    return source + ":" + std::to_string(p.line) + ":" + std::to_string(p.column);
  }
  [[noreturn]] void fail_at(const std::string& where, const std::string& key, const std::string& msg,
                            const std::string& allowed = "") const {
    std::string m = where + ": error: " + key + ": " + msg;
    if (!allowed.empty()) m += " (allowed: " + allowed + ")";
    throw SceneError(m);
  }
  // For cross-checks after reading: the location recorded when KEY was read.
  [[noreturn]] void fail_key(const std::string& key, const std::string& msg,
                             const std::string& allowed = "") const {
    auto it = where_key.find(key);
    fail_at(it != where_key.end() ? it->second : source, key, msg, allowed);
  }
};

// Reads one TOML table: typed getters with defaults and range checks, each of which declares its key as
// known; finish() rejects keys no getter asked for.
class Reader final : public KeyReader {
 public:
  Reader(Context& ctx, const toml::table* t, std::string path, const std::string& parent_where)
      : ctx_(ctx), t_(t), path_(std::move(path)), where_(ctx.where(t, parent_where)) {}

  const std::string& where() const { return where_; }
  const std::string& path() const { return path_; }
  std::string key_path(std::string_view k) const override {
    return path_.empty() ? std::string(k) : path_ + "." + std::string(k);
  }
  bool has(std::string_view k) const { return t_ && t_->get(k) != nullptr; }

  const toml::node* get(std::string_view k) {
    known_.emplace_back(k);
    const toml::node* n = t_ ? t_->get(k) : nullptr;
    ctx_.where_key[key_path(k)] = n ? ctx_.where(n, where_) : where_;
    return n;
  }
  void declare(std::string_view k) { known_.emplace_back(k); }
  std::string loc(const toml::node* n) const { return ctx_.where(n, where_); }

  [[noreturn]] void fail(const toml::node* n, std::string_view k, const std::string& msg,
                         const std::string& allowed = "") const {
    ctx_.fail_at(loc(n), key_path(k), msg, allowed);
  }
  [[noreturn]] void fail_at_key(std::string_view k, const std::string& msg,
                                const std::string& allowed) override {
    fail(t_ ? t_->get(k) : nullptr, k, msg, allowed);
  }
  [[noreturn]] void missing(std::string_view k, const std::string& what) const {
    ctx_.fail_at(where_, key_path(k), "missing required key '" + std::string(k) + "' (" + what + ")");
  }

  // A quantity: a TOML number (SI) or a string "NUMBER UNIT".
  static double quantity_of(const Reader& r, const toml::node& n, const std::string& key_label, Dimension d,
                            bool require_unit = false) {
    double v = 0.0;
    if (const auto* i = n.as_integer()) {
      v = static_cast<double>(i->get());
    } else if (const auto* f = n.as_floating_point()) {
      v = f->get();
    } else if (const auto* s = n.as_string()) {
      try {
        if (require_unit && parse_quantity(s->get()).dimension == dim::dimensionless)
          r.ctx_.fail_at(r.loc(&n), key_label, "give a unit, e.g. \"500 rpm\"", describe_dimension(d));
        v = parse_quantity(s->get(), d);
      } catch (const UnitError& e) {
        r.ctx_.fail_at(r.loc(&n), key_label, e.what(), describe_dimension(d));
      }
    } else {
      r.ctx_.fail_at(r.loc(&n), key_label,
                     std::string("wrong type: expected ") + describe_dimension(d) +
                         " (a number in SI or a string like \"1 mm\"), got " + type_name(n));
    }
    if (require_unit && !n.is_string())
      r.ctx_.fail_at(r.loc(&n), key_label, "give a unit, e.g. \"500 rpm\"", describe_dimension(d));
    if (!std::isfinite(v)) r.ctx_.fail_at(r.loc(&n), key_label, "value is not a finite number");
    return v;
  }

  double checked(const toml::node* n, std::string_view k, double v, Dimension d, Range range) const {
    if (!range.contains(v)) fail(n, k, "value " + with_unit(v, d) + " is out of range", range.text(d));
    return v;
  }

  std::optional<double> opt_quantity(std::string_view k, Dimension d, Range range = Range::any(),
                                     bool require_unit = false) {
    const toml::node* n = get(k);
    if (!n) return std::nullopt;
    return checked(n, k, quantity_of(*this, *n, key_path(k), d, require_unit), d, range);
  }
  double quantity(std::string_view k, Dimension d, double def, Range range = Range::any()) override {
    const std::optional<double> v = opt_quantity(k, d, range);
    return v ? *v : def;
  }
  double number(std::string_view k, double def, Range range = Range::any()) override {
    return quantity(k, dim::dimensionless, def, range);
  }
  // "auto" or a quantity; nullopt for "auto" or absent.
  std::optional<double> quantity_or_auto(std::string_view k, Dimension d, Range range) {
    const toml::node* n = get(k);
    if (!n) return std::nullopt;
    if (const auto* s = n->as_string(); s && s->get() == "auto") return std::nullopt;
    return checked(n, k, quantity_of(*this, *n, key_path(k), d), d, range);
  }

  std::int64_t integer(std::string_view k, std::int64_t def, std::int64_t lo, std::int64_t hi) override {
    const toml::node* n = get(k);
    if (!n) return def;
    return integer_of(n, k, lo, hi);
  }
  std::int64_t integer_of(const toml::node* n, std::string_view k, std::int64_t lo, std::int64_t hi) const {
    std::int64_t v = 0;
    if (const auto* i = n->as_integer()) {
      v = i->get();
    } else if (const auto* f = n->as_floating_point(); f && std::isfinite(f->get()) &&
                                                       f->get() == std::floor(f->get()) &&
                                                       std::abs(f->get()) < 9e18) {
      v = static_cast<std::int64_t>(f->get());  // 42e3 is a float in TOML
    } else {
      fail(n, k, std::string("wrong type: expected an integer, got ") + type_name(*n));
    }
    if (v < lo || v > hi) {
      const std::string allowed = hi == std::numeric_limits<std::int64_t>::max()
                                      ? ">= " + std::to_string(lo)
                                      : "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
      fail(n, k, "value " + std::to_string(v) + " is out of range", allowed);
    }
    return v;
  }

  bool boolean(std::string_view k, bool def) override {
    const toml::node* n = get(k);
    if (!n) return def;
    if (const auto* b = n->as_boolean()) return b->get();
    fail(n, k, std::string("wrong type: expected a boolean (true or false), got ") + type_name(*n));
  }

  std::optional<std::string> opt_string(std::string_view k) {
    const toml::node* n = get(k);
    if (!n) return std::nullopt;
    if (const auto* s = n->as_string()) return s->get();
    fail(n, k, std::string("wrong type: expected a string, got ") + type_name(*n));
  }
  std::string string(std::string_view k, const std::string& def) { return opt_string(k).value_or(def); }
  std::string choice(std::string_view k, const std::string& def, const std::vector<std::string>& options) {
    const std::optional<std::string> v = opt_string(k);
    if (!v) return def;
    if (std::find(options.begin(), options.end(), *v) != options.end()) return *v;
    const std::string s = suggestion(*v, options);
    fail(get_node(k), k, "unknown value '" + *v + "'" + (s.empty() ? "" : ", did you mean '" + s + "'?"),
         join(options));
  }
  // One of an enum's scene names (`names`, indexed by the enum's value).
  template <class Enum, std::size_t N>
  Enum choice_of(std::string_view k, Enum def, const std::array<const char*, N>& names) {
    const std::vector<std::string> options(names.begin(), names.end());
    const std::string v = choice(k, options[static_cast<std::size_t>(def)], options);
    return static_cast<Enum>(std::find(options.begin(), options.end(), v) - options.begin());
  }
  // Names that overrides can address: letters, digits, '_' and '-'.
  std::string name(std::string_view k, const std::string& def) {
    const std::string v = string(k, def);
    const bool ok = !v.empty() && std::all_of(v.begin(), v.end(), [](unsigned char c) {
      return std::isalnum(c) || c == '_' || c == '-';
    });
    if (!ok) fail(get_node(k), k, "bad name '" + v + "'", "letters, digits, '_' and '-', not empty");
    return v;
  }

  // [x, y, z] of numbers or quantity strings; a scalar gives (scalar, 0, 0) when scalar_is_x.
  std::optional<std::array<double, 3>> opt_vec3(std::string_view k, Dimension d, bool scalar_is_x = false) {
    const toml::node* n = get(k);
    if (!n) return std::nullopt;
    std::array<double, 3> out{};
    if (scalar_is_x && (n->is_number() || n->is_string())) {
      out[0] = quantity_of(*this, *n, key_path(k), d);
      return out;
    }
    const auto* a = n->as_array();
    if (!a || a->size() != 3)
      fail(n, k,
           std::string("wrong type: expected an array of 3 values ([x, y, z], each ") +
               describe_dimension(d) + (scalar_is_x ? ") or a single value for x" : ")") + ", got " +
               (a ? "an array of " + std::to_string(a->size()) : std::string(type_name(*n))));
    for (std::size_t i = 0; i < 3; ++i)
      out[i] = quantity_of(*this, *a->get(i), key_path(k) + "[" + std::to_string(i) + "]", d);
    return out;
  }
  std::array<double, 3> vec3(std::string_view k, Dimension d, std::array<double, 3> def) {
    return opt_vec3(k, d).value_or(def);
  }

  const toml::table* subtable(std::string_view k) {
    const toml::node* n = get(k);
    if (!n) return nullptr;
    if (const auto* t = n->as_table()) return t;
    fail(n, k, std::string("wrong type: expected a table, got ") + type_name(*n));
  }
  const toml::array* table_array(std::string_view k) {
    const toml::node* n = get(k);
    if (!n) return nullptr;
    const auto* a = n->as_array();
    if (!a || !a->is_array_of_tables())
      fail(n, k,
           std::string("wrong type: expected an array of tables ([[") + std::string(k) + "]]), got " +
               type_name(*n));
    return a;
  }

  // Rejects keys no getter asked for; `elsewhere` maps keys that belong to other variants to a reason.
  void finish(const std::map<std::string, std::string>& elsewhere = {}) const {
    if (!t_) return;
    for (auto&& [key, node] : *t_) {
      const std::string k(key.str());
      if (std::find(known_.begin(), known_.end(), k) != known_.end()) continue;
      std::string where = ctx_.where(&node, where_);
      if (!ctx_.override_of.count(&node) && key.source().begin.line > 0)
        where = ctx_.position(key.source().begin);
      if (auto it = elsewhere.find(k); it != elsewhere.end())
        ctx_.fail_at(where, key_path(k), "key '" + k + "' " + it->second, join(known_));
      const std::string s = suggestion(k, known_);
      ctx_.fail_at(where, key_path(k),
                   "unknown key '" + k + "'" + (s.empty() ? "" : ", did you mean '" + s + "'?"),
                   join(known_));
    }
  }

 private:
  Context& ctx_;
  const toml::table* t_;
  std::string path_;
  std::string where_;
  std::vector<std::string> known_;

  const toml::node* get_node(std::string_view k) const { return t_ ? t_->get(k) : nullptr; }
};

// ---- sections
// -------------------------------------------------------------------------------------------------

MaterialSpec read_material(Reader& r) {
  MaterialSpec m;
  if (!r.has("name")) r.missing("name", "every [[material]] needs a name");
  m.name = r.name("name", m.name);
  m.density_kg_m3 = r.quantity("density", dim::density, m.density_kg_m3, Range::positive());
  m.stiffness_n_per_m = r.quantity("stiffness", dim::stiffness, m.stiffness_n_per_m, Range::positive());
  m.poisson_ratio = r.number("poisson_ratio", m.poisson_ratio, Range::open(-1.0, 0.5));
  m.restitution = r.number("restitution", m.restitution, Range::closed(0.0, 1.0));
  m.friction = r.number("friction", m.friction, Range::nonnegative());
  m.rolling_friction = r.number("rolling_friction", m.rolling_friction, Range::nonnegative());
  m.surface_energy_j_m2 =
      r.quantity("surface_energy", dim::surface_energy, m.surface_energy_j_m2, Range::nonnegative());
  m.hamaker_j = r.quantity("hamaker", dim::energy, m.hamaker_j, Range::nonnegative());
  m.young_modulus_pa = r.quantity("young_modulus", dim::pressure, m.young_modulus_pa, Range::positive());
  r.finish();
  return m;
}

struct SceneReader {
  Context ctx;
  SceneSpec spec;

  std::string material_names() const {
    std::vector<std::string> names;
    for (const MaterialSpec& m : spec.materials) names.push_back(m.name);
    return join(names);
  }
  void check_material(Reader& r, std::string_view key, const std::string& name) const {
    for (const MaterialSpec& m : spec.materials)
      if (m.name == name) return;
    std::vector<std::string> names;
    for (const MaterialSpec& m : spec.materials) names.push_back(m.name);
    const std::string s = suggestion(name, names);
    r.fail(r.get(key), key,
           "unknown material '" + name + "'" + (s.empty() ? "" : ", did you mean '" + s + "'?"),
           "the names of the [[material]] tables: " + join(names));
  }

  SurfaceSpec surface(Reader& parent, std::string_view key, const SurfaceSpec& def) {
    Reader r(ctx, parent.subtable(key), parent.key_path(key), parent.where());
    SurfaceSpec s = def;
    s.friction = r.number("friction", def.friction, Range::nonnegative());
    s.rolling_friction = r.number("rolling_friction", def.rolling_friction, Range::nonnegative());
    s.surface_energy_j_m2 =
        r.quantity("surface_energy", dim::surface_energy, def.surface_energy_j_m2, Range::nonnegative());
    if (auto e = r.opt_quantity("restitution", dim::dimensionless, Range::closed(0.0, 1.0)))
      s.restitution = e;
    s.rolling_spin_relative = r.choice("rolling_spin", def.rolling_spin_relative ? "relative" : "absolute",
                                       {"absolute", "relative"}) == "relative";
    if (auto e = r.opt_quantity("young_modulus", dim::pressure, Range::positive())) s.young_modulus_pa = e;
    if (auto nu = r.opt_quantity("poisson_ratio", dim::dimensionless, Range::open(-1.0, 0.5)))
      s.poisson_ratio = nu;
    r.finish();
    return s;
  }

  void read_scene(Reader& root) {
    Reader r(ctx, root.subtable("scene"), "scene", root.where());
    spec.name = r.string("name", spec.name);
    spec.seed = static_cast<std::uint64_t>(
        r.integer("seed", static_cast<std::int64_t>(spec.seed), 0, std::numeric_limits<std::int64_t>::max()));
    r.finish();
  }

  void read_materials(Reader& root) {
    const toml::array* arr = root.table_array("material");
    if (!arr) {
      spec.materials.push_back(MaterialSpec{});
      return;
    }
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table* t = arr->get(i)->as_table();
      Reader named(ctx, t, "material." + std::to_string(i), root.where());
      const std::string nm = named.has("name") ? named.name("name", "") : std::to_string(i);
      Reader r(ctx, t, "material." + nm, root.where());
      MaterialSpec m = read_material(r);
      for (const MaterialSpec& other : spec.materials)
        if (other.name == m.name)
          r.fail(t->get("name"), "name", "duplicate material name '" + m.name + "'", "unique names");
      spec.materials.push_back(m);
    }
  }

  void read_powder(Reader& root) {
    const toml::table* t = root.subtable("powder");
    if (!t) return;
    Reader r(ctx, t, "powder", root.where());
    PowderSpec p;
    p.material = r.string("material", spec.materials.front().name);
    check_material(r, "material", p.material);
    if (!r.has("count")) r.missing("count", "the number of particles to generate, >= 0");
    p.count = r.integer("count", 0, 0, std::numeric_limits<std::int64_t>::max());
    const bool explicit_fit_params = r.has("radius_median") || r.has("sigma_ln");
    p.radius_median_m = r.quantity("radius_median", dim::length, p.radius_median_m, Range::positive());
    p.sigma_ln = r.number("sigma_ln", p.sigma_ln, Range::nonnegative());
    p.radius_min_m = r.quantity("radius_min", dim::length, p.radius_min_m, Range::positive());
    p.radius_max_m = r.quantity("radius_max", dim::length, p.radius_max_m, Range::positive());
    p.resample_out_of_range = r.boolean("resample_out_of_range", p.resample_out_of_range);
    if (const auto fit = r.opt_vec3("fit_d10_d50_d90", dim::length)) {
      const toml::node* n = t->get("fit_d10_d50_d90");
      if (!((*fit)[0] > 0.0 && (*fit)[0] < (*fit)[1] && (*fit)[1] < (*fit)[2]))
        r.fail(n, "fit_d10_d50_d90", "D10, D50, D90 must be positive and increasing", "0 < D10 < D50 < D90");
      if (explicit_fit_params)
        r.fail(n, "fit_d10_d50_d90", "give either fit_d10_d50_d90 or radius_median/sigma_ln, not both");
      p.fit_d10_d50_d90_m = fit;
    }
    r.finish();
    if (p.radius_min_m > p.radius_max_m)
      ctx.fail_key("powder.radius_min",
                   "radius_min " + with_unit(p.radius_min_m, dim::length) + " is larger than radius_max " +
                       with_unit(p.radius_max_m, dim::length),
                   "radius_min <= radius_max");
    spec.powder = p;
  }

  ExplicitParticle read_particle(Reader& r) {
    ExplicitParticle p;
    if (!r.has("position")) r.missing("position", "[x, y, z] of the particle centre");
    if (!r.has("radius")) r.missing("radius", "the particle radius, > 0");
    p.position_m = *r.opt_vec3("position", dim::length);
    p.radius_m = r.quantity("radius", dim::length, 0.0, Range::positive());
    p.velocity_m_s = r.vec3("velocity", dim::velocity, p.velocity_m_s);
    p.angular_velocity_rad_s = r.vec3("angular_velocity", dim::angular_velocity, p.angular_velocity_rad_s);
    p.material = r.string("material", spec.materials.front().name);
    check_material(r, "material", p.material);
    r.finish();
    return p;
  }

  void read_particles(Reader& root) {
    if (const toml::array* arr = root.table_array("particle")) {
      for (std::size_t i = 0; i < arr->size(); ++i) {
        Reader r(ctx, arr->get(i)->as_table(), "particle." + std::to_string(i), root.where());
        spec.particles.push_back(read_particle(r));
      }
    }
    // Compact form: [particles] unit = "um", material = "ti64", xyzr = [[x, y, z, r], ...].
    const toml::table* t = root.subtable("particles");
    if (!t) return;
    Reader r(ctx, t, "particles", root.where());
    double unit = 1.0;
    if (const toml::node* n = r.get("unit")) {
      const auto* s = n->as_string();
      if (!s)
        r.fail(n, "unit",
               std::string("wrong type: expected a length unit such as \"um\", got ") + type_name(*n));
      unit =
          Reader::quantity_of(r, toml::value<std::string>("1 " + s->get()), r.key_path("unit"), dim::length);
    }
    const std::string material = r.string("material", spec.materials.front().name);
    check_material(r, "material", material);
    const toml::node* n = r.get("xyzr");
    if (!n) r.missing("xyzr", "[[x, y, z, r], ...]");
    const auto* rows = n->as_array();
    if (!rows)
      r.fail(n, "xyzr", std::string("wrong type: expected an array of [x, y, z, r], got ") + type_name(*n));
    for (std::size_t i = 0; i < rows->size(); ++i) {
      const toml::node* row = rows->get(i);
      const std::string key = "xyzr[" + std::to_string(i) + "]";
      const auto* a = row->as_array();
      if (!a || a->size() != 4) r.fail(row, key, "wrong type: expected [x, y, z, r] (4 numbers)");
      std::array<double, 4> v{};
      for (std::size_t j = 0; j < 4; ++j) {
        const toml::node* e = a->get(j);
        if (!e->is_number())
          r.fail(e, key, std::string("wrong type: expected a number, got ") + type_name(*e));
        v[j] = e->is_integer() ? static_cast<double>(e->as_integer()->get()) : e->as_floating_point()->get();
        if (!std::isfinite(v[j])) r.fail(e, key, "value is not a finite number");
        v[j] *= unit;
      }
      if (!(v[3] > 0.0))
        r.fail(row, key, "radius " + with_unit(v[3], dim::length) + " is out of range", "> 0 m");
      ExplicitParticle p;
      p.position_m = {v[0], v[1], v[2]};
      p.radius_m = v[3];
      p.material = material;
      spec.particles.push_back(p);
    }
    r.finish();
  }

  SurfaceSpec default_surface() const {
    // Walls take the powder material's friction and adhesion unless a scene says otherwise (study.md).
    const std::string name = spec.powder ? spec.powder->material : spec.materials.front().name;
    SurfaceSpec s;
    for (const MaterialSpec& m : spec.materials)
      if (m.name == name) {
        s.friction = m.friction;
        s.rolling_friction = m.rolling_friction;
        s.surface_energy_j_m2 = m.surface_energy_j_m2;
      }
    return s;
  }

  void read_geometry(Reader& root) {
    Reader r(ctx, root.subtable("geometry"), "geometry", root.where());
    GeometrySpec& g = spec.geometry;
    g.width_y_m = r.quantity("width_y", dim::length, g.width_y_m, Range::positive());
    g.reservoir_length_m =
        r.quantity("reservoir_length", dim::length, g.reservoir_length_m, Range::positive());
    g.reservoir_x0_m = r.quantity("reservoir_x0", dim::length, -g.reservoir_length_m);
    g.reservoir_depth_m = r.quantity("reservoir_depth", dim::length, g.reservoir_depth_m, Range::positive());
    g.bed_length_m = r.quantity("bed_length", dim::length, g.bed_length_m, Range::positive());
    g.substrate_z_m = r.quantity("substrate_z", dim::length, g.substrate_z_m);
    g.reservoir_top_z_m = r.quantity("reservoir_top_z", dim::length, g.substrate_z_m);
    const std::optional<double> top = r.quantity_or_auto("domain_top_z", dim::length, Range::any());
    g.domain_top_auto = !top;
    if (top) g.domain_top_z_m = *top;
    g.floor_only = r.boolean("floor_only", g.floor_only);
    g.box_x_m = r.quantity("box_x", dim::length, g.box_x_m, Range::positive());
    const SurfaceSpec def = default_surface();
    g.substrate = surface(r, "substrate", def);
    g.walls = surface(r, "walls", def);
    r.finish();
    if (!g.domain_top_auto && !(g.domain_top_z_m > g.substrate_z_m))
      ctx.fail_key("geometry.domain_top_z",
                   "domain_top_z " + with_unit(g.domain_top_z_m, dim::length) + " is not above the substrate",
                   "> substrate_z = " + with_unit(g.substrate_z_m, dim::length));
    if (!g.floor_only && g.reservoir_x0_m + g.reservoir_length_m > 1e-12)
      ctx.fail_key("geometry.reservoir_x0",
                   "the reservoir [" + fmt(g.reservoir_x0_m) + ", " +
                       fmt(g.reservoir_x0_m + g.reservoir_length_m) +
                       "] m overlaps the bed, which starts at x = 0",
                   "reservoir_x0 + reservoir_length <= 0");
  }

  void read_stages(Reader& root) {
    Reader r(ctx, root.subtable("stages"), "stages", root.where());
    StagesSpec& s = spec.stages;
    s.fill_method = r.choice_of("fill", s.fill_method, kFillMethodNames);
    s.fill_volume_fraction =
        r.number("fill_volume_fraction", s.fill_volume_fraction, Range::closed(0.01, 0.3));
    s.settle_kinetic_energy_j =
        r.quantity("settle_kinetic_energy", dim::energy, s.settle_kinetic_energy_j, Range::positive());
    s.settle_speed_rms_m_s = r.opt_quantity("settle_speed_rms", dim::velocity, Range::positive());
    if (s.settle_speed_rms_m_s && r.has("settle_kinetic_energy"))
      ctx.fail_key(
          "stages.settle_speed_rms",
          "give either settle_speed_rms or settle_kinetic_energy (the settle's criterion), not both");
    s.settle_max_time_s = r.quantity("settle_max_time", dim::time, s.settle_max_time_s, Range::nonnegative());
    s.piston_speed_m_s = r.quantity("piston_speed", dim::velocity, s.piston_speed_m_s, Range::positive());
    s.piston_stroke_m = r.quantity_or_auto("piston_stroke", dim::length, Range::positive()).value_or(-1.0);
    s.spread_velocity_m_s =
        r.quantity("spread_velocity", dim::velocity, s.spread_velocity_m_s, Range::positive());
    s.final_settle_time_s =
        r.quantity("final_settle_time", dim::time, s.final_settle_time_s, Range::nonnegative());
    s.max_time_s = r.quantity("max_time", dim::time, s.max_time_s, Range::positive());
    if (r.has("fixed_steps"))
      s.fixed_steps =
          static_cast<double>(r.integer("fixed_steps", 0, 1, std::numeric_limits<std::int64_t>::max()));
    else
      r.declare("fixed_steps");
    r.finish();
  }

  void read_numerics(Reader& root) {
    Reader r(ctx, root.subtable("numerics"), "numerics", root.where());
    NumericsSpec& n = spec.numerics;
    n.dt_s = r.quantity_or_auto("dt", dim::time, Range::positive());
    n.force_dt = r.boolean("force_dt", n.force_dt);
    // Above 1 the step exceeds physics.md's critical step: allowed only as a forced choice, for the study of
    // error against run time (benchmarks/README.md); the guards still stop a blow-up.
    n.dt_safety = r.number("dt_safety", n.dt_safety, Range::left_open(0.0, kMaxForcedDtSafety));
    if (n.dt_safety > 1.0 && !n.force_dt)
      r.fail_at_key("dt_safety",
                    "above 1: dt = " + keys::fmt(n.dt_safety) + " x the critical step of physics.md",
                    "(0, 1], or up to " + keys::fmt(kMaxForcedDtSafety) + " with numerics.force_dt = true");
    n.skin_m = r.quantity("skin", dim::length, n.skin_m, Range::positive());
    n.per_particle_skins =
        r.choice("skin_mode", std::string(n.per_particle_skins ? "per_particle" : "uniform"),
                 {"uniform", "per_particle"}) == "per_particle";
    n.skin_target_steps = r.number("skin_target_steps", n.skin_target_steps, Range::closed(1.0, 1e6));
    n.skin_max_m = r.quantity_or_auto("skin_max", dim::length, Range::closed(n.skin_m, kInf));
    n.reorder_every = static_cast<int>(r.integer("reorder_every", n.reorder_every, 0, 1000000));
    n.mixed_pair_precision =
        r.choice("pair_precision", std::string(n.mixed_pair_precision ? "mixed" : "double"),
                 {"double", "mixed"}) == "mixed";
    n.tension_cutoff = r.boolean("tension_cutoff", n.tension_cutoff);
    n.adhesion_cutoff_gap_m = r.quantity_or_auto("adhesion_cutoff_gap", dim::length, Range::positive());
    n.gravity_m_s2 = r.vec3("gravity", dim::acceleration, n.gravity_m_s2);
    n.max_overlap_fraction =
        r.number("max_overlap_fraction", n.max_overlap_fraction, Range::left_open(0.0, 2.0));
    n.max_speed_factor = r.number("max_speed_factor", n.max_speed_factor, Range::positive());
    n.freeze = r.boolean("freeze", n.freeze);
    n.freeze_speed_m_s = r.quantity("freeze_speed", dim::velocity, n.freeze_speed_m_s, Range::positive());
    n.freeze_wake_speed_m_s =
        r.quantity_or_auto("freeze_wake_speed", dim::velocity, Range::closed(n.freeze_speed_m_s, kInf));
    n.freeze_quiet_time_s =
        r.quantity("freeze_quiet_time", dim::time, n.freeze_quiet_time_s, Range::nonnegative());
    n.freeze_check_every = r.integer("freeze_check_every", n.freeze_check_every, 1, 100000);
    n.freeze_body_margin_m = r.quantity_or_auto("freeze_body_margin", dim::length, Range::nonnegative());
    r.finish();
  }

  void read_contact(Reader& root) {
    Reader r(ctx, root.subtable("contact"), "contact", root.where());
    const std::vector<std::string> laws(kNormalLawNames.begin(), kNormalLawNames.end());
    const std::string law =
        r.choice("normal_law", std::string(normal_law_name(spec.contact.normal_law)), laws);
    for (std::size_t k = 0; k < laws.size(); ++k)
      if (law == laws[k]) spec.contact.normal_law = static_cast<NormalLaw>(k);
    r.finish();
  }

  // Hertz-Mindlin needs every material's Young's modulus; the error points at the material's table (or, for
  // the implicit default material, at the law's key).
  void check_contact_law() {
    if (spec.contact.normal_law != NormalLaw::HertzMindlin) return;
    for (const MaterialSpec& m : spec.materials) {
      if (m.young_modulus_pa > 0.0) continue;
      const std::string key = "material." + m.name + ".young_modulus";
      const auto at =
          ctx.where_key.count(key) ? ctx.where_key.at(key) : ctx.where_key.at("contact.normal_law");
      ctx.fail_at(at, key,
                  "missing: contact.normal_law = \"" + std::string(normal_law_name(spec.contact.normal_law)) +
                      "\" needs every material's Young's modulus",
                  "> 0 Pa, e.g. young_modulus = \"110 GPa\"");
    }
  }

  void read_motion(Reader& tool, ToolSpec& t) {
    Reader r(ctx, tool.subtable("motion"), tool.key_path("motion"), tool.where());
    MotionSpec& m = t.motion;
    m.velocity_m_s = r.opt_vec3("velocity", dim::velocity, true)
                         .value_or(std::array<double, 3>{spec.stages.spread_velocity_m_s, 0.0, 0.0});
    m.start_time_s = r.quantity("start_time", dim::time, m.start_time_s, Range::nonnegative());
    m.ramp_time_s = r.quantity("ramp_time", dim::time, m.ramp_time_s, Range::nonnegative());
    m.omega_rad_s = r.quantity("omega", dim::angular_velocity, m.omega_rad_s);
    if (const toml::table* ot = r.subtable("oscillation")) {
      Reader o(ctx, ot, r.key_path("oscillation"), r.where());
      if (!o.has("amplitude")) o.missing("amplitude", "the angle amplitude A of alpha(t) = A sin(2 pi f t)");
      m.oscillation_amplitude_rad = *o.opt_quantity("amplitude", dim::angle, Range::left_open(0.0, kPi));
      const std::optional<double> f = o.opt_quantity("frequency", dim::frequency, Range::positive());
      const std::optional<double> w =
          o.opt_quantity("equivalent_rpm", dim::angular_velocity, Range::positive(), true);
      if (f && w)
        o.fail(ot->get("equivalent_rpm"), "equivalent_rpm",
               "the oscillation is given both as frequency and as equivalent_rpm; give one",
               "frequency or equivalent_rpm");
      if (!f && !w) o.missing("frequency", "or equivalent_rpm: the oscillation needs one of them");
      m.oscillation_frequency_hz = f ? *f : walls::oscillation_frequency_hz(*w, m.oscillation_amplitude_rad);
      o.finish();
    }
    r.finish();
    const ToolKindEntry& kind = tool_kind_entry(t.kind);
    if (!kind.can_rotate && (m.omega_rad_s != 0.0 || m.oscillation_amplitude_rad != 0.0))
      ctx.fail_key(r.key_path(m.omega_rad_s != 0.0 ? "omega" : "oscillation"),
                   std::string("a ") + kind.name + " does not rotate",
                   std::string("omega = 0 and no oscillation for kind = \"") + kind.name + "\"");
  }

  void read_tools(Reader& root) {
    const toml::array* arr = root.table_array("tool");
    if (!arr) return;
    std::vector<std::string> kinds;
    for (const ToolKindEntry* e : tool_kinds()) kinds.emplace_back(e->name);
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::table* tt = arr->get(i)->as_table();
      Reader first(ctx, tt, "tool." + std::to_string(i), root.where());
      if (!first.has("kind")) first.missing("kind", join(kinds));
      const std::string kind = first.choice("kind", "roller", kinds);
      const std::string name = first.name("name", kind);
      Reader r(ctx, tt, "tool." + name, root.where());
      r.declare("kind");
      r.declare("name");
      ToolSpec t;
      t.name = name;
      const ToolKindEntry* entry = nullptr;
      for (const ToolKindEntry* e : tool_kinds())
        if (kind == e->name) entry = e;
      t.kind = entry->kind;
      for (const ToolSpec& other : spec.tools)
        if (other.name == name)
          r.fail(tt->get("name") ? tt->get("name") : tt, "name",
                 "duplicate tool name '" + name + "' (a tool without a name is named by its kind)",
                 "unique names");

      // The kind's own keys (its registry entry); another kind's keys get a message that names their kinds.
      entry->read_keys(r, t);
      std::map<std::string, std::string> elsewhere;
      for (const ToolKindEntry* e : tool_kinds())
        for (const char* k : e->keys) {
          if (std::find(entry->keys.begin(), entry->keys.end(), std::string_view(k)) != entry->keys.end() ||
              elsewhere.count(k))
            continue;
          std::string owners;
          for (const ToolKindEntry* o : tool_kinds())
            if (std::find(o->keys.begin(), o->keys.end(), std::string_view(k)) != o->keys.end())
              owners += (owners.empty() ? "\"" : " or \"") + std::string(o->name) + "\"";
          elsewhere[k] = "applies to kind = " + owners + " only";
        }
      t.gap_m = r.quantity("gap", dim::length, t.gap_m, Range::positive());
      const GeometrySpec& g = spec.geometry;
      t.start_x_m = r.quantity("start_x", dim::length, entry->default_start_x_m(t, g));
      t.end_x_m = r.quantity("end_x", dim::length, entry->default_end_x_m(t, g));
      read_motion(r, t);
      t.surface = surface(r, "surface", default_surface());
      r.finish(elsewhere);

      if (!(t.end_x_m > t.start_x_m))
        ctx.fail_key(r.key_path("end_x"),
                     "end_x " + with_unit(t.end_x_m, dim::length) + " is not ahead of start_x " +
                         with_unit(t.start_x_m, dim::length),
                     "end_x > start_x (the tool travels in +x)");
      if (!g.floor_only && t.start_x_m >= g.bed_length_m)
        ctx.fail_key(r.key_path("start_x"),
                     "the tool is outside the domain: it starts beyond the end of the bed",
                     "< bed_length = " + with_unit(g.bed_length_m, dim::length));
      if (!g.floor_only && !spec.stages.fixed_steps && !(t.motion.velocity_m_s[0] > 0.0))
        ctx.fail_key(r.key_path("motion.velocity"), "the tool must move in +x to reach end_x",
                     "velocity x > 0");
      spec.tools.push_back(t);
    }
  }

  void read_packing(Reader& root) {
    Reader r(ctx, root.subtable("packing"), "packing", root.where());
    PackingSpec& p = spec.packing;
    p.bin_size_m = r.quantity("bin_size", dim::length, p.bin_size_m, kPackingCellRange);
    p.voxel_size_m = r.quantity("voxel_size", dim::length, p.voxel_size_m, kPackingCellRange);
    p.window_start_m = r.quantity("window_start", dim::length, p.window_start_m, Range::nonnegative());
    p.window_length_m = r.quantity("window_length", dim::length, p.window_length_m, Range::positive());
    p.method = r.choice_of("method", p.method, kPackingMethodNames);
    p.bin_height = r.choice_of("bin_height", p.bin_height, kBinHeightNames);
    p.subbin_size_m = r.quantity_or_auto("subbin_size", dim::length, kPackingCellRange);
    p.exclude = r.choice_of("exclude", p.exclude, kLayerExclusionNames);
    p.pile_margin_length_m =
        r.quantity("pile_margin_length", dim::length, p.pile_margin_length_m, Range::nonnegative());
    p.starved_min_length_m =
        r.quantity("starved_min_length", dim::length, p.starved_min_length_m, kStarvedMinLengthRange);
    r.finish();
    if (const auto fault = check_packing_params(p)) ctx.fail_key(fault->key, fault->message, fault->allowed);
    if (!spec.geometry.floor_only &&
        p.window_start_m + p.window_length_m > spec.geometry.bed_length_m * (1 + 1e-12))
      ctx.fail_key("packing.window_length", "the window ends beyond the bed",
                   "window_start + window_length <= bed_length = " +
                       with_unit(spec.geometry.bed_length_m, dim::length));
  }

  // Whole bins only (the packing field makes no partial bins): refused before the run, not after it. The
  // bin's own voxels and sub-bins are check_packing_params's (read_packing).
  void check_whole_bins() {
    const PackingSpec& p = spec.packing;
    const auto whole_bins = [&](const char* key, double length_m) {
      if (whole_multiple(length_m, p.bin_size_m) == 0.0)
        ctx.fail_key(key,
                     with_unit(length_m, dim::length) + " is not a whole number (>= 1) of bins of " +
                         with_unit(p.bin_size_m, dim::length),
                     "a positive integer multiple of packing.bin_size");
    };
    if (!spec.geometry.floor_only) whole_bins("packing.window_length", p.window_length_m);  // else: box_x
    whole_bins("geometry.width_y", spec.geometry.width_y_m);
    if (spec.geometry.floor_only) whole_bins("geometry.box_x", spec.geometry.box_x_m);
  }

  void read_output(Reader& root) {
    Reader r(ctx, root.subtable("output"), "output", root.where());
    OutputSpec& o = spec.output;
    o.snapshot_interval_s =
        r.quantity("snapshot_interval", dim::time, o.snapshot_interval_s, Range::nonnegative());
    o.tool_force_interval_s =
        r.quantity("tool_force_interval", dim::time, o.tool_force_interval_s, Range::nonnegative());
    o.checkpoint_interval_s =
        r.quantity("checkpoint_interval", dim::time, o.checkpoint_interval_s, Range::nonnegative());
    r.finish();
  }

  // The removal box must hold every tool's full height: powder a roller carries over its top stays in the
  // simulation. "auto" puts the top 2 mm plus the rise of a grain thrown off the rim above the highest tool.
  void resolve_domain_top() {
    GeometrySpec& g = spec.geometry;
    const double g_abs = std::max(std::hypot(spec.numerics.gravity_m_s2[0], spec.numerics.gravity_m_s2[1],
                                             spec.numerics.gravity_m_s2[2]),
                                  1e-3);
    double needed = g.substrate_z_m;
    std::string which;
    for (const ToolSpec& t : spec.tools) {
      const double v = tool_rim_speed(t);
      // the rise of a grain thrown off the rim, capped (without gravity nothing comes back anyway)
      const double top = tool_top_z(t, g.substrate_z_m) + 2e-3 + std::min(v * v / (2.0 * g_abs), 20e-3);
      if (top > needed) {
        needed = top;
        which = t.name;
      }
    }
    if (g.domain_top_auto) {
      g.domain_top_z_m = std::max(g.substrate_z_m + 10e-3, needed);
      return;
    }
    for (const ToolSpec& t : spec.tools) {
      const double top = tool_top_z(t, g.substrate_z_m);
      if (top >= g.domain_top_z_m)
        ctx.fail_key("geometry.domain_top_z",
                     "domain_top_z " + with_unit(g.domain_top_z_m, dim::length) + " cuts through tool '" +
                         t.name + "', whose top reaches " + with_unit(top, dim::length) +
                         " (powder it carries would be deleted)",
                     "\"auto\" or > " + with_unit(top, dim::length) + " (auto gives " +
                         with_unit(std::max(g.substrate_z_m + 10e-3, needed), dim::length) + ")");
    }
  }

  // The layer is evaluated where no tool is: at the end of the spread every tool's rear edge must lie past
  // the window's end by the contact reach (two of the largest particles: powder hanging from the tool).
  void check_tools_leave_window(double d_max_m) {
    if (spec.geometry.floor_only || spec.stages.fixed_steps) return;
    const double window_end = spec.packing.window_start_m + spec.packing.window_length_m;
    const double reach = 2.0 * d_max_m;
    for (const ToolSpec& t : spec.tools) {
      const double behind = tool_kind_entry(t.kind).behind_m(t);
      const double rear = t.end_x_m - behind;
      if (rear < window_end + reach)
        ctx.fail_key(
            "tool." + t.name + ".end_x",
            "at the end of the spread the tool's rear edge is at x = " + with_unit(rear, dim::length) + ", " +
                with_unit(window_end + reach - rear, dim::length) +
                " short of clearing the quality window (it ends at " + with_unit(window_end, dim::length) +
                ", plus a contact reach of " + with_unit(reach, dim::length) +
                "): the layer would be evaluated under the tool",
            ">= " + with_unit(window_end + reach + behind, dim::length));
    }
  }

  // Checks that need several sections.
  void cross_checks() {
    check_contact_law();
    for (const ToolSpec& t : spec.tools)
      if (!spec.geometry.domain_top_auto &&
          spec.geometry.substrate_z_m + t.gap_m >= spec.geometry.domain_top_z_m)
        ctx.fail_key(
            "tool." + t.name + ".gap",
            "the tool is outside the domain: its bottom is at or above domain_top_z",
            "substrate_z + gap < domain_top_z = " + with_unit(spec.geometry.domain_top_z_m, dim::length));
    resolve_domain_top();
    double d_max_m = 0.0;
    if (spec.powder && spec.powder->count > 0) d_max_m = 2.0 * spec.powder->radius_max_m;
    for (const ExplicitParticle& p : spec.particles) d_max_m = std::max(d_max_m, 2.0 * p.radius_m);
    const double reach_m = d_max_m + spec.numerics.skin_m;
    const auto periodic = [&](const char* key, double length_m) {
      if (length_m < 2.0 * reach_m)
        ctx.fail_key(key,
                     "periodic length " + with_unit(length_m, dim::length) +
                         " is smaller than twice the neighbour reach (largest particle diameter " +
                         with_unit(d_max_m, dim::length) + " + skin " +
                         with_unit(spec.numerics.skin_m, dim::length) + ")",
                     ">= " + with_unit(2.0 * reach_m, dim::length));
    };
    periodic("geometry.width_y", spec.geometry.width_y_m);
    if (spec.geometry.floor_only) periodic("geometry.box_x", spec.geometry.box_x_m);
    for (const ToolSpec& t : spec.tools)
      if (t.gap_m < d_max_m)
        ctx.fail_key("tool." + t.name + ".gap",
                     "gap " + with_unit(t.gap_m, dim::length) +
                         " is smaller than the largest particle diameter " + with_unit(d_max_m, dim::length),
                     ">= " + with_unit(d_max_m, dim::length));
    check_whole_bins();
    check_tools_leave_window(d_max_m);
  }

  void convert(const toml::table& root_table) {
    Reader root(ctx, &root_table, "", ctx.source + ":1:1");
    read_scene(root);
    read_materials(root);
    read_powder(root);
    read_particles(root);
    read_geometry(root);
    read_stages(root);
    read_numerics(root);
    read_contact(root);
    read_tools(root);
    read_packing(root);
    read_output(root);
    root.finish();
    cross_checks();
  }
};

// ---- overrides
// ------------------------------------------------------------------------------------------------

std::string trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return std::string(s);
}

[[noreturn]] void override_fail(const std::string& text, const std::string& key, const std::string& msg,
                                const std::string& allowed = "") {
  std::string m = "override '" + text + "': error: " + (key.empty() ? "" : key + ": ") + msg;
  if (!allowed.empty()) m += " (allowed: " + allowed + ")";
  throw SceneError(m);
}

// "tool.roller.motion.omega" or "particle[0].radius" -> segments.
std::vector<std::string> split_key(const std::string& text, const std::string& key) {
  std::string k;
  for (char c : key) {
    if (c == '[')
      k += '.';
    else if (c != ']')
      k += c;
  }
  std::vector<std::string> segs;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = k.find('.', start);
    segs.push_back(k.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const std::string& s : segs) {
    const bool ok = !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
      return std::isalnum(c) || c == '_' || c == '-';
    });
    if (!ok)
      override_fail(
          text, "", "bad override syntax: bad key path '" + key + "'",
          "KEY.PATH=VALUE with keys of letters, digits, '_', '-', and [N] or .N for array elements");
  }
  return segs;
}

// "KEY.PATH = VALUE" -> the trimmed key and value (both required).
std::pair<std::string, std::string> split_override(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos)
    override_fail(text, "", "bad override syntax: no '='", "KEY.PATH=VALUE, e.g. powder.count=5000");
  const std::string key = trim(std::string_view(text).substr(0, eq));
  const std::string value = trim(std::string_view(text).substr(eq + 1));
  if (key.empty()) override_fail(text, "", "bad override syntax: empty key", "KEY.PATH=VALUE");
  if (value.empty()) override_fail(text, key, "bad override syntax: empty value", "KEY.PATH=VALUE");
  return {key, value};
}

// The implicit default material can be overridden like a declared one: an override of
// material.<default name> creates its [[material]] entry (marked as the override's).
toml::node* insert_default_material(toml::table& cur, Context& ctx, const std::string& text) {
  toml::array arr;
  arr.push_back(toml::table{{"name", MaterialSpec{}.name}});
  auto [it, inserted] = cur.insert_or_assign("material", std::move(arr));
  toml::node* n = &it->second;
  ctx.override_of[n] = text;
  ctx.override_of[n->as_array()->get(0)] = text;
  ctx.override_of[n->as_array()->get(0)->as_table()->get("name")] = text;
  return n;
}

// The element of the array of tables `a` (key segment `s`: tool, material, particle) that `sel` names: by
// its name (a tool's kind too) or by its index.
toml::table* select_element(toml::array& a, const std::string& s, const std::string& sel,
                            const std::string& text, const std::string& key) {
  toml::table* found = nullptr;
  std::vector<std::string> names;
  for (std::size_t j = 0; j < a.size(); ++j) {
    toml::table* e = a.get(j)->as_table();
    std::string nm;
    if (const auto* v = e->get_as<std::string>("name"))
      nm = v->get();
    else if (const auto* kd = e->get_as<std::string>("kind"); kd && s == "tool")
      nm = kd->get();
    if (!nm.empty()) names.push_back(nm);
    if (nm == sel || std::to_string(j) == sel) found = e;
  }
  if (!found) {
    const std::string sug = suggestion(sel, names);
    override_fail(text, key,
                  "no " + s + " named '" + sel + "'" + (sug.empty() ? "" : ", did you mean '" + sug + "'?"),
                  "names: " + join(names) + "; or an index 0.." + std::to_string(a.size() - 1));
  }
  return found;
}

// Walks the key's segments but the last from the root, creating the tables that are missing (marked as the
// override's), and returns the table the last segment goes into.
toml::table* table_for_override(toml::table& root, Context& ctx, const std::string& text,
                                const std::string& key, const std::vector<std::string>& segs) {
  toml::table* cur = &root;
  std::string path;
  for (std::size_t i = 0; i + 1 < segs.size(); ++i) {
    const std::string& s = segs[i];
    path += (path.empty() ? "" : ".") + s;
    toml::node* n = cur->get(s);
    if (!n) {
      if (s == "material" && segs[i + 1] == MaterialSpec{}.name)
        n = insert_default_material(*cur, ctx, text);
      else if (s == "tool" || s == "material" || s == "particle")
        override_fail(text, key, "the scene has no [[" + s + "]] table to select from");
    }
    if (!n) {
      auto [it, inserted] = cur->insert_or_assign(s, toml::table{});
      ctx.override_of[&it->second] = text;
      cur = it->second.as_table();
      continue;
    }
    if (toml::table* t = n->as_table()) {
      cur = t;
      continue;
    }
    toml::array* a = n->as_array();
    if (!a || !a->is_array_of_tables())
      override_fail(text, key, "'" + path + "' is " + type_name(*n) + ", not a table");
    if (i + 2 >= segs.size())
      override_fail(text, key, "name a key inside an element of '" + path + "'",
                    path + ".NAME.KEY or " + path + ".INDEX.KEY");
    const std::string& sel = segs[++i];
    cur = select_element(*a, s, sel, text, key);
    path += "." + sel;
  }
  return cur;
}

// Sets table[name] to the value: a TOML value if it parses as one, else a string (so -250 rpm needs no
// quotes). Returns the node placed.
toml::node* place_override_value(toml::table& table, const std::string& name, const std::string& value) {
  toml::table parsed;
  bool is_toml = false;
  try {
    parsed = toml::parse("v = " + value);
    is_toml = parsed.size() == 1 && parsed.contains("v");
  } catch (const toml::parse_error&) {
  }
  toml::node* placed = nullptr;
  if (is_toml) {
    parsed.get("v")->visit(
        [&](auto&& v) { placed = &table.insert_or_assign(name, std::move(v)).first->second; });
  } else {
    placed = &table.insert_or_assign(name, value).first->second;
  }
  return placed;
}

// Marks the node and everything inside it (array elements, table values) as coming from the override.
void mark_as_override(Context& ctx, toml::node& node, const std::string& text) {
  ctx.override_of[&node] = text;
  if (toml::array* arr = node.as_array())
    for (toml::node& e : *arr) mark_as_override(ctx, e, text);
  if (toml::table* t = node.as_table())
    for (auto&& [k, e] : *t) mark_as_override(ctx, e, text);
}

void apply_override(toml::table& root, Context& ctx, const std::string& text) {
  const auto [key, value] = split_override(text);
  const std::vector<std::string> segs = split_key(text, key);
  toml::table* table = table_for_override(root, ctx, text, key, segs);
  mark_as_override(ctx, *place_override_value(*table, segs.back(), value), text);
}

}  // namespace

SceneSpec parse_scene_string(std::string_view text, const std::string& source_name,
                             const std::vector<std::string>& overrides) {
  SceneReader reader;
  reader.ctx.source = source_name;
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    reader.ctx.fail_at(reader.ctx.position(e.source().begin), "syntax", std::string(e.description()));
  }
  for (const std::string& o : overrides) apply_override(root, reader.ctx, o);
  reader.convert(root);
  SceneSpec spec = std::move(reader.spec);
  spec.numerics.freeze_set = static_cast<bool>(root.at_path("numerics.freeze"));
  spec.source_path = source_name;
  spec.source_text = std::string(text);
  if (!overrides.empty()) {
    spec.source_text += "\n# Overrides (--set), applied to the scene above:\n";
    for (const std::string& o : overrides) spec.source_text += "# --set " + o + "\n";
  }
  return spec;
}

SceneSpec parse_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path + ": error: cannot open the scene file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_scene_string(ss.str(), path, overrides);
}

}  // namespace spreadsim
