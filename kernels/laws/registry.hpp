// The law registry: the normal laws a scene can choose (one row each in NormalLawTypes, one file each in
// kernels/laws/), the optional terms (tangential, rolling, adhesion), and the Features code that numbers
// every combination. System's pair and wall loops are instantiated for every code from this list
// (dispatch_table), so a new law or term adds a row here, not a hand-written table entry.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <tuple>
#include <utility>

#include "kernels/laws/hertz_mindlin.hpp"
#include "kernels/laws/normal.hpp"

namespace spreadsim {

// Rows of the registry: NormalLaw value k is the k-th type of NormalLawTypes.
enum class NormalLaw : std::uint8_t { Linear = 0, HertzMindlin = 1 };
using NormalLawTypes = std::tuple<LinearSpringDashpot, HertzMindlin>;
inline constexpr std::size_t kNormalLawCount = std::tuple_size_v<NormalLawTypes>;
template <NormalLaw kLaw>
using NormalLawType = std::tuple_element_t<static_cast<std::size_t>(kLaw), NormalLawTypes>;

// The scene names (contact.normal_law), in registry order.
inline constexpr auto kNormalLawNames = []<std::size_t... I>(std::index_sequence<I...>) {
  return std::array<std::string_view, kNormalLawCount>{
      std::tuple_element_t<I, NormalLawTypes>::kSceneName...};
}
(std::make_index_sequence<kNormalLawCount>{});
inline constexpr std::string_view normal_law_name(NormalLaw law) {
  return kNormalLawNames[static_cast<std::size_t>(law)];
}

// Which terms a scene uses (decided once at set-up): compiled into the pair and wall loops.
struct Features {
  bool tangential = true;
  bool rolling = true;
  bool adhesion = true;
  NormalLaw normal_law = NormalLaw::Linear;
  friend constexpr bool operator==(Features, Features) = default;
};

// Feature code: the normal law's row times 2^3, plus one bit per optional term.
inline constexpr std::size_t kOptionalTerms = 3;
inline constexpr std::size_t kFeatureCodes = kNormalLawCount << kOptionalTerms;
constexpr std::size_t feature_code(Features f) {
  return static_cast<std::size_t>(f.normal_law) << kOptionalTerms | (f.tangential ? 4u : 0u) |
         (f.rolling ? 2u : 0u) | (f.adhesion ? 1u : 0u);
}
constexpr Features features_of_code(std::size_t code) {
  return {(code & 4u) != 0, (code & 2u) != 0, (code & 1u) != 0,
          static_cast<NormalLaw>(code >> kOptionalTerms)};
}
static_assert(feature_code(features_of_code(kFeatureCodes - 1)) == kFeatureCodes - 1);

// {make.template operator()<features_of_code(0)>(), ...}: one entry per code, e.g. the member function
// pointers of a loop's instantiations. Index it with feature_code.
template <class Make>
constexpr auto dispatch_table(Make make) {
  return [&]<std::size_t... I>(std::index_sequence<I...>) {
    return std::array{make.template operator()<features_of_code(I)>()...};
  }
  (std::make_index_sequence<kFeatureCodes>{});
}

// The law's largest stiffness for the stable time step (physics.md section 6 with k_max from the law).
inline double time_step_stiffness(NormalLaw law, const ContactParams& p, const ImpactScale& s) {
  return [&]<std::size_t... I>(std::index_sequence<I...>) {
    double k = 0.0;
    ((static_cast<std::size_t>(law) == I
          ? (k = std::tuple_element_t<I, NormalLawTypes>::time_step_stiffness(p, s))
          : 0.0),
     ...);
    return k;
  }
  (std::make_index_sequence<kNormalLawCount>{});
}

}  // namespace spreadsim
