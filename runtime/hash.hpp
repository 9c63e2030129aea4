// The one hash of the runtime: 64-bit FNV-1a over bytes, for the state hash (System::state_hash: determinism
// tests and checkpoint consistency) and the scene text's hash (scene_text_hash: a checkpoint's scene). The
// offset basis is 1469598103934665603, not FNV's published 14695981039346656037 (a digit short): kept,
// because every stored checkpoint and recorded state hash was made with it.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace spreadsim {

struct Fnv1a {
  std::uint64_t value = 1469598103934665603ull;

  void add(const void* data, std::size_t bytes) {
    const auto* c = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < bytes; ++k) value = (value ^ c[k]) * 1099511628211ull;
  }
  void add(std::string_view text) { add(text.data(), text.size()); }
};

}  // namespace spreadsim
