#pragma once
// The bindings' error rule: C++ errors come out as ValueError with their message (which names the
// file and field); Python errors and std::bad_alloc (MemoryError) pass through.
#include <pybind11/pybind11.h>

#include <new>
#include <stdexcept>

namespace navenv::python {

template <class F>
auto guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const pybind11::error_already_set&) {
    throw;
  } catch (const pybind11::builtin_exception&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    throw pybind11::value_error(e.what());
  }
}

}  // namespace navenv::python
