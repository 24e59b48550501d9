// A kind's own data (its parameters or its state) inside a plain struct that does not
// know the kind: the struct is declared in the kind's source file and nowhere else,
// stored here in place (fixed size, no heap), copied with the box, and reached by
// get<T>(), which checks that the box holds a T (type safety at the cost of one
// comparison; a wrong kind is a programming error and aborts).
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>

namespace keyhole {

namespace box_detail {
struct Ops {
  void (*copy)(void* to, const void* from);
};
template <class T>
inline constexpr Ops ops{[](void* to, const void* from) { ::new (to) T(*static_cast<const T*>(from)); }};
}  // namespace box_detail

template <std::size_t Bytes>
class KindBox {
 public:
  KindBox() = default;
  KindBox(const KindBox& o) { assign(o); }
  KindBox& operator=(const KindBox& o) {
    if (this != &o) assign(o);
    return *this;
  }

  template <class T>
  T& emplace(const T& value) {
    static_assert(sizeof(T) <= Bytes, "the kind's struct is larger than its box: raise the box's size");
    static_assert(alignof(T) <= 16, "the kind's struct needs more alignment than the box gives");
    static_assert(std::is_trivially_destructible_v<T>, "a kind's struct holds plain data (no destructor)");
    ops_ = &box_detail::ops<T>;
    return *::new (static_cast<void*>(bytes_)) T(value);
  }
  template <class T>
  T& get() {
    if (ops_ != &box_detail::ops<T>) std::abort();
    return *std::launder(reinterpret_cast<T*>(bytes_));
  }
  template <class T>
  const T& get() const {
    if (ops_ != &box_detail::ops<T>) std::abort();
    return *std::launder(reinterpret_cast<const T*>(bytes_));
  }
  template <class T>
  bool holds() const {
    return ops_ == &box_detail::ops<T>;
  }
  bool empty() const { return ops_ == nullptr; }

 private:
  void assign(const KindBox& o) {
    ops_ = o.ops_;
    if (ops_) ops_->copy(bytes_, o.bytes_);
  }
  const box_detail::Ops* ops_ = nullptr;
  alignas(16) unsigned char bytes_[Bytes];
};

}  // namespace keyhole
