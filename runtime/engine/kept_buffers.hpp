// Buffers kept from one rebuild to the next (their contents rewritten every time). std::vector grows by
// doubling and keeps the old storage until the new one is filled, so a kept buffer that grows by a few
// percent can hold three times its size at the moment of growth and twice it ever after: at 105,000
// particles the per-pair buffers dominate the peak memory. These two grow to the size asked plus an eighth,
// after freeing the old storage (callers rewrite the contents).
#pragma once
#include <cstddef>
#include <vector>

namespace spreadsim {

// Room for n: where the capacity is short, the old storage is freed first and n plus an eighth reserved.
template <class T>
void reserve_kept(std::vector<T>& v, std::size_t n) {
  if (n > v.capacity()) {
    std::vector<T>().swap(v);
    v.reserve(n + n / 8);
  }
}

// n elements, contents unspecified where it grew (value-initialised), kept where it did not.
template <class T>
void resize_kept(std::vector<T>& v, std::size_t n) {
  reserve_kept(v, n);
  v.resize(n);
}

// n copies of value.
template <class T>
void assign_kept(std::vector<T>& v, std::size_t n, const T& value) {
  reserve_kept(v, n);
  v.assign(n, value);
}

}  // namespace spreadsim
