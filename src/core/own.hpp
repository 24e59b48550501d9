// A kind's own data (its model, its state) held in a std::any by a struct that does
// not know the kind, taken out as the kind's file knows it: a box holding another
// kind's data is a programming error and aborts (rather than a null dereference).
#pragma once

#include <any>
#include <cstdlib>

namespace keyhole {

template <class T>
const T& own_as(const std::any& own) {
  const T* p = std::any_cast<T>(&own);
  if (!p) std::abort();
  return *p;
}

template <class T>
T& own_as(std::any& own) {
  T* p = std::any_cast<T>(&own);
  if (!p) std::abort();
  return *p;
}

}  // namespace keyhole
