// navenv._env: the env side of the Python package. Two cores with one interface, wrapped by
// navenv.VectorEnv (python/navenv/vector.py): InProcess (a VecEnv in this process, its outputs
// in StepBuffers) and Remote (a navenv-server through protocol::Client, its outputs in the
// segment). Both hand out numpy arrays over their own memory; the step fields come from
// NAVENV_STEP_FIELDS, never listed here. Stepping releases the GIL, so an env takes one call at a
// time (Core::enter): a second thread is refused, never let in to free or rewrite what the first
// one uses.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "navenv/env/action_check.hpp"
#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env_spec.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/step_fields.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/launch.hpp"
#include "navenv/protocol/layout.hpp"
#include "navenv/protocol/segment.hpp"
#include "navenv/util/child_process.hpp"
#include "navenv/util/json_file.hpp"
#include "navenv/util/timeout.hpp"

namespace py = pybind11;
namespace proto = navenv::protocol;

namespace {

using Actions = py::array_t<float, py::array::c_style | py::array::forcecast>;
using ResetOps = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;
using Seeds = py::array_t<std::uint64_t, py::array::c_style | py::array::forcecast>;

py::object g_server_error;  // navenv._env.ServerError (navenv.ServerError)

[[noreturn]] void raise_server_error(const std::string& what) {
  PyErr_SetString(g_server_error.ptr(), what.c_str());
  throw py::error_already_set();
}

// The interrupt hook of every blocking wait (protocol::ClientOptions::interrupt, a child's
// stop), called with the GIL released: runs the signal handlers, so that Ctrl-C raises
// KeyboardInterrupt in the waiting thread (the main thread; others see no signals).
void check_signals() {
  py::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
}

// A timeout argument in seconds as milliseconds; ValueError naming the argument otherwise.
std::chrono::milliseconds timeout_arg(const char* name, double seconds) {
  try {
    return navenv::timeout_from_seconds(name, seconds);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
}

// A numpy array over memory that `owner` keeps alive: (rows,) for width 0, else (rows, width).
template <class T>
py::array view(T* p, int rows, int width, py::handle owner) {
  std::vector<py::ssize_t> shape = {rows};
  if (width > 0) shape.push_back(width);
  return py::array_t<T>(shape, p, owner);
}

// Every array of a group (or of all envs) by field name: actions, then the step fields.
py::dict field_views(const navenv::GroupArrays& g, py::handle owner) {
  py::dict d;
  d["actions"] = view(g.actions, g.count, g.action_dim, owner);
#define NAVENV_X(name, type, width, info, meaning) \
  d[#name] =                                       \
      view(g.out.name, g.count,                    \
           navenv::StepFieldWidth::width == navenv::StepFieldWidth::obs ? g.obs_dim : 0, owner);
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
  return d;
}

void check_shape(const Actions& a, int rows, int dim, const char* what) {
  if (a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != dim) {
    // numpy's spelling of the shape: (8,), (4, 3), ()
    std::ostringstream msg;
    msg << what << ": actions of shape (";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) msg << (i ? ", " : "") << a.shape(i);
    msg << (a.ndim() == 1 ? ",)" : ")") << ", expected (" << rows << ", " << dim << ")";
    throw py::value_error(msg.str());
  }
}

// True for the dtypes copied and zeroed as bytes: numbers and bools (not objects, whose bytes
// are references, nor strings and records).
bool plain_dtype(const py::array& a) {
  const char k = a.dtype().kind();
  return k == 'b' || k == 'i' || k == 'u' || k == 'f' || k == 'c';
}

// h as a C-contiguous numeric array of `rows` rows, or a ValueError that starts with `who`. A
// borrow of what is not an ndarray would read a str's bytes as an array's.
py::array rows_array(const py::handle& h, std::size_t rows, const char* who) {
  if (!py::isinstance<py::array>(h))
    throw py::value_error(std::string(who) + ": expected numpy arrays, got " +
                          std::string(py::str(py::type::of(h).attr("__name__"))));
  auto a = py::reinterpret_borrow<py::array>(h);
  if (!(a.flags() & py::array::c_style) || a.ndim() < 1 || !plain_dtype(a) ||
      static_cast<std::size_t>(a.shape(0)) != rows)
    throw py::value_error(std::string(who) + ": expected C-contiguous numeric arrays of " +
                          std::to_string(rows) + " rows");
  return a;
}

// A fresh, uninitialised C-order array of dtype `descr` (borrowed) and shape dims[0..nd).
py::object fresh_array(PyObject* descr, int nd, const Py_intptr_t* dims) {
  auto& api = py::detail::npy_api::get();
  Py_INCREF(descr);  // PyArray_NewFromDescr steals it
  PyObject* p =
      api.PyArray_NewFromDescr_(api.PyArray_Type_, descr, nd, dims, nullptr, nullptr, 0, nullptr);
  if (!p) throw py::error_already_set();
  return py::reinterpret_steal<py::object>(p);
}

char* array_data(const py::handle& a) { return py::detail::array_proxy(a.ptr())->data; }

void set_read_only(const py::handle& a) {
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
}

// An empty dict with room for n keys (no resizes while it is filled).
py::dict presized_dict(std::size_t n) {
  PyObject* p = _PyDict_NewPresized(static_cast<Py_ssize_t>(n));
  if (!p) throw py::error_already_set();
  return py::reinterpret_steal<py::dict>(p);
}

void set_item(const py::dict& d, const py::object& key, const py::handle& value) {
  if (PyDict_SetItem(d.ptr(), key.ptr(), value.ptr()) != 0) throw py::error_already_set();
}

py::object interned(const std::string& s) {
  PyObject* p = PyUnicode_InternFromString(s.c_str());
  if (!p) throw py::error_already_set();
  return py::reinterpret_steal<py::object>(p);
}

/// navenv.VectorEnv's step results in one call: over the views of one row range (a group, or
/// all envs) it makes what step()/recv() return, (obs, rewards, terminations, truncations,
/// infos), Gymnasium's infos with every `_key` mask. It reads the episode flags in one pass;
/// with copy, every array returned is fresh (rows under a False mask zeroed, as Gymnasium
/// leaves them); without, the views themselves. The masks: one shared read-only all-True array
/// per key set where every env has the key (true_info, true_reset), else a fresh read-only one.
/// Made once per row range by python/navenv/vector.py, which passes the tables' names: its
/// _Views says which arrays are which. (The Python code it replaced did this with a dozen numpy
/// and dict calls, 6.5 us of a 64-env step on average, 1.2 us now: docs/performance.md, Python.)
class StepResult {
 public:
  // per_step: obs, reward, terminated, truncated, then one array per info name; final (same-step):
  // final_obs, the info names' arrays, the end names'; end: the end names' arrays. flags:
  // (terminated as uint8, truncated as uint8, elapsed_step int32). step_only: the info names
  // that a restarted env does not report (masked), reset: the others. mode: 0 next-step, 1
  // same-step, 2 disabled.
  StepResult(const py::tuple& per_step, const py::tuple& final_fields, const py::tuple& end,
             const py::tuple& flags, const py::tuple& info_names, const py::tuple& end_names,
             const std::vector<int>& step_only, const std::vector<int>& reset, int mode, bool copy,
             const py::array& true_info, const py::array& true_reset)
      : mode_(mode), copy_(copy), true_info_(true_info), true_reset_(true_reset) {
    if (mode < 0 || mode > 2) throw py::value_error("StepResult: mode must be 0, 1 or 2");
    if (flags.size() != 3) throw py::value_error("StepResult: flags must be 3 arrays");
    const auto term = flag_array(flags[0], 1), trunc = flag_array(flags[1], 1);
    const auto elapsed = flag_array(flags[2], 4);
    rows_ = static_cast<std::size_t>(term.size());
    if (static_cast<std::size_t>(trunc.size()) != rows_ ||
        static_cast<std::size_t>(elapsed.size()) != rows_)
      throw py::value_error("StepResult: flag arrays of different lengths");
    term_ = reinterpret_cast<const std::uint8_t*>(term.data());
    trunc_ = reinterpret_cast<const std::uint8_t*>(trunc.data());
    elapsed_ = static_cast<const std::int32_t*>(elapsed.data());
    flags_ = flags;
    const std::size_t ni = info_names.size(), ne = end_names.size();
    if (per_step.size() != 4 + ni || final_fields.size() != 1 + ni + ne || end.size() != ne)
      throw py::value_error("StepResult: the array tuples do not match the names");
    for (const py::handle h : per_step) per_step_.push_back(field(h));
    for (const py::handle h : final_fields) final_.push_back(field(h));
    for (const py::handle h : end) end_.push_back(field(h));
    keys(info_names, info_keys_, info_masks_);
    keys(end_names, end_keys_, end_masks_);
    step_only_.assign(ni, false);
    for (int i : step_only) step_only_.at(index(i, ni)) = true;
    for (int i : reset) reset_.push_back(static_cast<int>(index(i, ni)));
    step_only_idx_ = step_only;
    for (const char* k : {"final_obs", "_final_obs", "final_info", "_final_info"})
      final_keys_.push_back(interned(k));
    bool_descr_ = py::dtype::of<bool>();
    const auto n = static_cast<Py_intptr_t>(rows_);
    mask_dims_ = {n};
    if (true_info_.size() != n || true_reset_.size() != n)
      throw py::value_error("StepResult: true masks of the wrong length");
  }

  std::size_t rows() const { return rows_; }

  py::tuple build() {
    int flags = 0;  // bit 0: an episode ended; bit 1: an env restarted (elapsed 0)
    for (std::size_t i = 0; i < rows_; ++i)
      flags |= ((term_[i] | trunc_[i]) ? 1 : 0) | (elapsed_[i] == 0 ? 2 : 0);
    const bool any_ended = flags & 1;
    const bool next = mode_ == 0, same = mode_ == 1;
    // Where the step-only infos are reported: all envs but those that restarted (next-step) or
    // whose episode ended (same-step: their top-level info is the new episode's reset info).
    py::object keep;
    if ((next && (flags & 2)) || (same && any_ended)) {
      keep = mask_array(keep_ring_);
      bool* k = reinterpret_cast<bool*>(array_data(keep));
      for (std::size_t i = 0; i < rows_; ++i)
        k[i] = next ? elapsed_[i] != 0 : !(term_[i] | trunc_[i]);
    }
    const Rows all, keep_rows = keep ? rows_of(keep) : Rows{};
    py::tuple result(5);
    for (std::size_t k = 0; k < 4; ++k)
      PyTuple_SET_ITEM(result.ptr(), k, out(per_step_[k], all).release().ptr());
    const std::size_t ni = info_keys_.size(), ne = end_keys_.size();
    py::dict infos = presized_dict(2 * (ni + ne) + 4);
    for (std::size_t i = 0; i < ni; ++i)
      set_item(infos, info_keys_[i], out(per_step_[4 + i], step_only_[i] ? keep_rows : all));
    if (!keep) {
      for (std::size_t i = 0; i < ni; ++i) set_item(infos, info_masks_[i], true_info_);
    } else {
      for (int i : step_only_idx_) set_item(infos, info_masks_[static_cast<std::size_t>(i)], keep);
      for (int i : reset_) set_item(infos, info_masks_[static_cast<std::size_t>(i)], true_reset_);
    }
    if (any_ended) {
      py::object mask = mask_array(mask_ring_);  // where an episode ended
      bool* m = reinterpret_cast<bool*>(array_data(mask));
      for (std::size_t i = 0; i < rows_; ++i) m[i] = (term_[i] | trunc_[i]) != 0;
      const Rows ended = rows_of(mask);
      if (same) {
        // The ended envs' last step goes to final_obs/final_info, as SyncVectorEnv puts it.
        py::object fo = out(final_[0], ended);
        py::dict fin = presized_dict(2 * (ni + ne));
        for (std::size_t i = 0; i < ni; ++i)
          set_item(fin, info_keys_[i], out(final_[1 + i], ended));
        for (std::size_t j = 0; j < ne; ++j)
          set_item(fin, end_keys_[j], out(final_[1 + ni + j], ended));
        for (std::size_t i = 0; i < ni; ++i) set_item(fin, info_masks_[i], mask);
        for (std::size_t j = 0; j < ne; ++j) set_item(fin, end_masks_[j], mask);
        set_item(infos, final_keys_[0], fo);
        set_item(infos, final_keys_[1], mask);
        set_item(infos, final_keys_[2], fin);
        set_item(infos, final_keys_[3], mask);
      } else {
        for (std::size_t j = 0; j < ne; ++j) set_item(infos, end_keys_[j], out(end_[j], ended));
        for (std::size_t j = 0; j < ne; ++j) set_item(infos, end_masks_[j], mask);
      }
    }
    PyTuple_SET_ITEM(result.ptr(), 4, infos.release().ptr());
    return result;
  }

 private:
  // The arrays one output handed out in the last two builds (copy). When the older one is
  // referenced by nothing else any more (refcount 1: only this ring; no weak reference) and is
  // as it was made (its dtype, shape, strides, flags, data, no base), the next build fills it
  // again instead of making a fresh array: nothing else can reach it, so it cannot be told
  // from a fresh one, and the arrays a caller keeps are never touched. Two deep, as a loop
  // `obs, ... = envs.step(a)` still holds the previous step's arrays while the next is made.
  struct Ring {
    static constexpr int kMaxDims = 4;  // arrays of more dimensions are always fresh
    struct Entry {
      py::object a;
      char* data = nullptr;
      int flags = 0;
      std::array<Py_intptr_t, kMaxDims> strides{};
    };
    Entry older, newer;
  };

  struct Field {
    py::array a;  // the view (holds the memory)
    const char* data = nullptr;
    std::size_t bytes = 0, row = 0;
    std::vector<Py_intptr_t> dims;
    py::object dtype;  // a's dtype when the StepResult was made
    Ring ring;
  };

  // The keys of names (str): each, and its mask's "_" + name.
  static void keys(const py::tuple& names, std::vector<py::object>& key,
                   std::vector<py::object>& mask) {
    for (const py::handle h : names) {
      if (!PyUnicode_CheckExact(h.ptr())) throw py::value_error("StepResult: names must be str");
      key.push_back(py::reinterpret_borrow<py::object>(h));
      mask.push_back(interned("_" + py::cast<std::string>(h)));
    }
  }

  static std::size_t index(int i, std::size_t n) {
    if (i < 0 || static_cast<std::size_t>(i) >= n)
      throw py::value_error("StepResult: info index out of range");
    return static_cast<std::size_t>(i);
  }

  static py::array flag_array(const py::handle& h, int itemsize) {
    if (!py::isinstance<py::array>(h))
      throw py::value_error("StepResult: flags must be numpy arrays");
    const auto a = py::reinterpret_borrow<py::array>(h);
    const char k = a.dtype().kind();
    if (!(a.flags() & py::array::c_style) || a.ndim() != 1 || a.itemsize() != itemsize ||
        (itemsize == 1 ? k != 'u' : k != 'i'))
      throw py::value_error("StepResult: flags must be C-contiguous uint8, uint8, int32 arrays");
    return a;
  }

  Field field(const py::handle& h) const {
    const py::array a = rows_array(h, rows_, "StepResult");
    Field f;
    f.a = a;
    f.data = static_cast<const char*>(a.data());
    f.bytes = static_cast<std::size_t>(a.nbytes());
    f.row = rows_ ? f.bytes / rows_ : 0;
    f.dims.assign(a.shape(), a.shape() + a.ndim());
    f.dtype = py::reinterpret_borrow<py::object>(py::detail::array_proxy(a.ptr())->descr);
    return f;
  }

  // numpy's PyArrayObject_fields up to weakreflist (the same in numpy 1.x and 2.x).
  struct ArrayFields {
    PyObject ob_base;  // PyObject_HEAD
    char* data;
    int nd;
    Py_intptr_t* dimensions;
    Py_intptr_t* strides;
    PyObject* base;
    PyObject* descr;
    int flags;
    PyObject* weakreflist;
  };

  static bool reusable(const Ring::Entry& e, PyObject* descr,
                       const std::vector<Py_intptr_t>& dims) {
    PyObject* o = e.a.ptr();
    if (!o || Py_REFCNT(o) != 1 || Py_TYPE(o) != py::detail::npy_api::get().PyArray_Type_)
      return false;
    const auto* p = reinterpret_cast<const ArrayFields*>(o);
    return p->data == e.data && p->flags == e.flags && p->base == nullptr && p->descr == descr &&
           p->weakreflist == nullptr && p->nd == static_cast<int>(dims.size()) &&
           p->nd <= Ring::kMaxDims && std::equal(dims.begin(), dims.end(), p->dimensions) &&
           std::equal(p->strides, p->strides + p->nd, e.strides.begin());
  }

  // An array of dtype descr and shape dims to fill: the ring's older one if it can be used
  // again (see Ring), else a fresh one (read-only if asked); it becomes the ring's newer one.
  static py::object take(Ring& r, PyObject* descr, const std::vector<Py_intptr_t>& dims,
                         bool read_only) {
    py::object a;
    if (reusable(r.older, descr, dims)) {
      a = std::move(r.older.a);
    } else {
      a = fresh_array(descr, static_cast<int>(dims.size()), dims.data());
      if (read_only) set_read_only(a);
    }
    const auto* p = reinterpret_cast<const ArrayFields*>(a.ptr());
    r.older = std::move(r.newer);
    Ring::Entry& n = r.newer;
    n.a = a;
    n.data = p->data;
    n.flags = p->flags;
    std::copy(p->strides, p->strides + std::min(p->nd, Ring::kMaxDims), n.strides.begin());
    return a;
  }

  // Rows of a mask: where it is true, and how many are.
  struct Rows {
    const bool* m = nullptr;  // nullptr: all rows
    std::size_t count = 0;
  };

  Rows rows_of(const py::object& mask) const {
    Rows r;
    r.m = reinterpret_cast<const bool*>(array_data(mask));
    for (std::size_t i = 0; i < rows_; ++i) r.count += r.m[i] ? 1 : 0;
    return r;
  }

  // The array handed out for a field: the view, or (copy) a fresh copy, the rows outside `rows`
  // zeroed: a block copy (or zeroing) with the few rows that differ done one by one, as
  // ended or restarted envs are few.
  py::object out(Field& f, const Rows& rows) {
    if (!copy_) return f.a;
    py::object c = take(f.ring, f.dtype.ptr(), f.dims, false);
    char* dst = array_data(c);
    if (!rows.m) {
      std::memcpy(dst, f.data, f.bytes);
    } else if (2 * rows.count >= rows_) {
      std::memcpy(dst, f.data, f.bytes);
      for (std::size_t i = 0; i < rows_; ++i)
        if (!rows.m[i]) std::memset(dst + i * f.row, 0, f.row);
    } else {
      std::memset(dst, 0, f.bytes);
      for (std::size_t i = 0; i < rows_; ++i)
        if (rows.m[i]) std::memcpy(dst + i * f.row, f.data + i * f.row, f.row);
    }
    return c;
  }

  // A read-only bool mask of rows_ to fill (from the ring: see Ring).
  py::object mask_array(Ring& r) { return take(r, bool_descr_.ptr(), mask_dims_, true); }

  int mode_;
  bool copy_;
  std::size_t rows_ = 0;
  const std::uint8_t *term_ = nullptr, *trunc_ = nullptr;
  const std::int32_t* elapsed_ = nullptr;
  py::tuple flags_;  // holds the flag arrays' memory
  std::vector<Field> per_step_, final_, end_;
  std::vector<py::object> info_keys_, info_masks_, end_keys_, end_masks_, final_keys_;
  std::vector<bool> step_only_;
  std::vector<int> step_only_idx_, reset_;
  py::array true_info_, true_reset_;
  py::dtype bool_descr_;
  std::vector<Py_intptr_t> mask_dims_;
  Ring keep_ring_, mask_ring_;  // the masks' (fresh ones in copy=False too)
};

/// navenv.wrappers.ClipAction's clip over a box (low, high): a fresh float32 array of x limited
/// to [low, high] element by element, exactly np.minimum(np.maximum(x, low), high) (NaN kept),
/// for x a C-contiguous, aligned, native float32 ndarray (not a subclass) of the box's shape;
/// None for anything else, which numpy then clips (broadcasting, other dtypes, subclasses).
class Clip {
 public:
  Clip(const py::array_t<float, py::array::c_style | py::array::forcecast>& low,
       const py::array_t<float, py::array::c_style | py::array::forcecast>& high) {
    if (low.ndim() != high.ndim() ||
        !std::equal(low.shape(), low.shape() + low.ndim(), high.shape()))
      throw py::value_error("Clip: low and high of different shapes");
    dims_.assign(low.shape(), low.shape() + low.ndim());
    low_.assign(low.data(), low.data() + low.size());
    high_.assign(high.data(), high.data() + high.size());
    descr_ = py::dtype::of<float>();
  }

  py::object operator()(const py::handle& x) const {
    auto& api = py::detail::npy_api::get();
    if (Py_TYPE(x.ptr()) != api.PyArray_Type_) return py::none();
    const auto* a = py::detail::array_proxy(x.ptr());
    const auto* d = py::detail::array_descriptor_proxy(a->descr);
    constexpr int kNeed =
        py::detail::npy_api::NPY_ARRAY_C_CONTIGUOUS_ | py::detail::npy_api::NPY_ARRAY_ALIGNED_;
    if (d->type_num != py::detail::npy_api::NPY_FLOAT_ || d->byteorder == '>' ||
        (a->flags & kNeed) != kNeed || a->nd != static_cast<int>(dims_.size()) ||
        !std::equal(dims_.begin(), dims_.end(), a->dimensions))
      return py::none();
    py::object c = fresh_array(descr_.ptr(), static_cast<int>(dims_.size()), dims_.data());
    const auto* src = reinterpret_cast<const float*>(a->data);
    auto* dst = reinterpret_cast<float*>(array_data(c));
    for (std::size_t i = 0; i < low_.size(); ++i) {
      // numpy's maximum then minimum: a NaN operand wins in each.
      float v = (src[i] >= low_[i] || std::isnan(src[i])) ? src[i] : low_[i];
      dst[i] = (v <= high_[i] || std::isnan(v)) ? v : high_[i];
    }
    return c;
  }

 private:
  std::vector<Py_intptr_t> dims_;
  std::vector<float> low_, high_;
  py::dtype descr_;
};

/// What navenv.VectorEnv drives: reset and step of all envs, and the group pair send/recv.
class Core {
 public:
  virtual ~Core() = default;
  int num_envs() const { return num_envs_; }
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  const std::vector<std::pair<int, int>>& groups() const { return groups_; }
  const std::string& spec_json() const { return spec_json_; }
  bool closed() const { return closed_; }
  int pending() const { return static_cast<int>(pending_); }
  /// True if fields(-1), one view of all envs, exists.
  virtual bool contiguous() const = 0;

  /// Claims the env for the calling thread until leave() (nested claims of one thread count):
  /// navenv.VectorEnv holds it across a call and the reading of its results. A call from another
  /// thread meanwhile is refused at once (RuntimeError), not queued: a second stepper of one env
  /// is a bug (its steps would interleave with the first one's), and a refusal names it where a
  /// queue would hide it, or deadlock a close behind a wait. The GIL makes check and claim one.
  void enter(const std::string& what) {
    const unsigned long me = PyThread_get_thread_ident();
    if (depth_ > 0 && owner_ != me)
      throw std::runtime_error(std::string("navenv: ") + what + ": another thread is inside " +
                               what_ +
                               " of this env (one call at a time: give each thread its "
                               "own env, or wait for that call to return)");
    if (native_)
      throw std::runtime_error(std::string("navenv: ") + what + " called inside " + what_ +
                               " of this env (from a signal handler?); one call at a time");
    if (depth_++ == 0) {
      owner_ = me;
      what_ = what;
    }
  }
  void leave() {
    if (depth_ > 0 && owner_ == PyThread_get_thread_ident()) --depth_;
  }

  /// Views of group g's arrays, or of all envs for g = -1 (where they are contiguous).
  virtual py::dict fields(int g, py::handle self) = 0;
  virtual void reset(std::optional<std::uint64_t> seed) = 0;
  /// VecEnv::reset_some over all envs: ops (num_envs,) ResetOp codes, seeds (num_envs,).
  virtual void reset_some(const ResetOps& ops, const Seeds& seeds) = 0;
  /// Steps every env with actions (num_envs, action_dim).
  void step(const Actions& a) {
    Call call(*this, "step()");
    step_all(a);
  }
  /// step(a), then r.build() under the same claim: navenv.VectorEnv.step in one call (the
  /// results are read before any other call of this env can rewrite the buffers).
  py::tuple step_result(const Actions& a, StepResult& r) {
    Call call(*this, "step()");
    step_all(a);
    return r.build();
  }
  virtual void send(int g, const Actions& a) = 0;
  virtual int recv() = 0;
  virtual void close() = 0;

 protected:
  // The step of every env, inside step()'s claim.
  virtual void step_all(const Actions& a) = 0;

  // enter/leave around one C++ call; while it runs (the GIL maybe released) no other call of
  // this env gets in, not even one of the same thread (a signal handler run by a wait's hook).
  class Call {
   public:
    Call(Core& c, const char* what) : c_(c) {
      c_.enter(what);
      c_.native_ = true;
    }
    ~Call() {
      c_.native_ = false;
      c_.leave();
    }
    Call(const Call&) = delete;
    Call& operator=(const Call&) = delete;

   private:
    Core& c_;
  };

  void check_open(const char* what) const {
    if (closed_) throw std::runtime_error(std::string("navenv: ") + what + " on a closed env");
  }
  void check_idle(const char* what) const {
    if (pending_ > 0)
      throw std::runtime_error(std::string("navenv: ") + what + " while " +
                               std::to_string(pending_) +
                               " groups are in flight (recv() them first)");
  }
  void check_reset_arrays(const ResetOps& ops, const Seeds& seeds) const {
    if (ops.ndim() != 1 || ops.shape(0) != num_envs_ || seeds.ndim() != 1 ||
        seeds.shape(0) != num_envs_)
      throw py::value_error("reset_some: ops and seeds must have shape (" +
                            std::to_string(num_envs_) + ",)");
  }
  void check_group(int g) const {
    if (g < 0 || g >= static_cast<int>(groups_.size()))
      throw py::value_error("navenv: group " + std::to_string(g) + " outside [0, " +
                            std::to_string(groups_.size()) + ")");
  }

  int num_envs_ = 0, obs_dim_ = 0, action_dim_ = 0;
  std::vector<std::pair<int, int>> groups_;
  std::string spec_json_;
  bool closed_ = false;
  std::size_t pending_ = 0;

 private:
  unsigned long owner_ = 0;  // the thread of the claim
  int depth_ = 0;
  std::string what_;     // the outermost claimed call
  bool native_ = false;  // a Call runs
};

/// A VecEnv in this process. Outputs live in StepBuffers that outlive close() (views may
/// still point at them); send() steps its group at once and recv() hands groups back in order.
class InProcess final : public Core {
 public:
  InProcess(const std::string& dataset, int num_envs, int num_groups, const std::string& split,
            const std::string& order, std::uint64_t seed, const std::string& autoreset,
            const std::string& config_json, const std::string& config_path) {
    navenv::EnvConfig cfg;
    if (!config_path.empty())
      cfg = navenv::load_env_config(config_path);
    else if (!config_json.empty())
      cfg = navenv::env_config_from_json(navenv::parse_json_text(config_json, "config"), "config");
    navenv::VecEnvConfig vc;
    vc.num_envs = num_envs;
    vc.split = navenv::parse_split(split);
    if (order != "random" && order != "ordered")
      throw std::invalid_argument("order '" + order + "': expected 'random' or 'ordered'");
    vc.order = order == "random" ? navenv::TaskOrder::random : navenv::TaskOrder::ordered;
    vc.seed = seed;
    vc.autoreset = navenv::parse_autoreset(autoreset);
    navenv::check_num_envs(num_envs);
    // The server's split of envs into groups, so that recv() hands out the same rows.
    const proto::Layout l = proto::compute_layout(num_envs, num_groups, 1, 1, 0);
    scenario_ = std::make_unique<navenv::Scenario>(navenv::load_dataset(dataset, cfg.vehicle), cfg);
    env_ = std::make_unique<navenv::VecEnv>(*scenario_, vc);
    num_envs_ = num_envs;
    obs_dim_ = scenario_->obs_dim();
    action_dim_ = navenv::VecEnv::action_dim;
    for (int g = 0; g < num_groups; ++g)
      groups_.emplace_back(l.groups[static_cast<std::size_t>(g)].first,
                           l.groups[static_cast<std::size_t>(g)].count);
    buffers_ = std::make_unique<navenv::StepBuffers>(num_envs, obs_dim_);
    actions_.assign(static_cast<std::size_t>(num_envs) * action_dim_, 0.0f);
    spec_json_ = navenv::vec_env_spec_json(*env_, dataset).dump();
  }

  bool contiguous() const override { return true; }

  /// The map of every task of the split, in task order.
  std::vector<int> task_maps() const {
    std::vector<int> m;
    for (const navenv::Task& t : scenario_->dataset().tasks(env_->config().split))
      m.push_back(t.map);
    return m;
  }

  py::dict fields(int g, py::handle self) override {
    if (g != -1) check_group(g);
    navenv::GroupArrays a;
    a.group = g;
    a.first = g < 0 ? 0 : groups_.at(static_cast<std::size_t>(g)).first;
    a.count = g < 0 ? num_envs_ : groups_.at(static_cast<std::size_t>(g)).second;
    a.obs_dim = obs_dim_;
    a.action_dim = action_dim_;
    a.actions = actions_.data() + static_cast<std::ptrdiff_t>(a.first) * action_dim_;
    a.out = buffers_->view().rows_from(a.first, obs_dim_);
    return field_views(a, self);
  }

  void reset(std::optional<std::uint64_t> seed) override {
    Call call(*this, "reset()");
    check_open("reset()");
    check_idle("reset()");
    py::gil_scoped_release nogil;
    if (seed) env_->reseed(0, num_envs_, *seed);
    env_->reset(0, num_envs_, buffers_->view());
  }

  void reset_some(const ResetOps& ops, const Seeds& seeds) override {
    Call call(*this, "reset()");
    check_open("reset()");
    check_idle("reset()");
    check_reset_arrays(ops, seeds);
    py::gil_scoped_release nogil;
    env_->reset_some(0, num_envs_, ops.data(), seeds.data(), buffers_->view());
  }

  void step_all(const Actions& a) override {
    check_open("step()");
    check_idle("step()");
    check_shape(a, num_envs_, action_dim_, "step()");
    std::memcpy(actions_.data(), a.data(), sizeof(float) * actions_.size());
    py::gil_scoped_release nogil;
    env_->step(0, num_envs_, actions_.data(), buffers_->view());
  }

  void send(int g, const Actions& a) override {
    Call call(*this, "send()");
    check_open("send()");
    check_group(g);
    for (int q : queue_)
      if (q == g)
        throw std::runtime_error("navenv: send(): group " + std::to_string(g) +
                                 " is already in flight (recv() it first)");
    const auto [first, count] = groups_[static_cast<std::size_t>(g)];
    check_shape(a, count, action_dim_, "send()");
    float* acts = actions_.data() + static_cast<std::ptrdiff_t>(first) * action_dim_;
    std::memcpy(acts, a.data(), sizeof(float) * static_cast<std::size_t>(count) * action_dim_);
    {
      py::gil_scoped_release nogil;
      env_->step(first, count, acts, buffers_->view().rows_from(first, obs_dim_));
    }
    queue_.push_back(g);
    pending_ = queue_.size();
  }

  int recv() override {
    Call call(*this, "recv()");
    check_open("recv()");
    if (queue_.empty()) throw std::runtime_error("navenv: recv() with no group in flight");
    const int g = queue_.front();
    queue_.pop_front();
    pending_ = queue_.size();
    return g;
  }

  void close() override {
    Call call(*this, "close()");
    if (closed_) return;
    closed_ = true;
    queue_.clear();
    pending_ = 0;
    env_.reset();
    scenario_.reset();
  }

 private:
  std::unique_ptr<navenv::Scenario> scenario_;
  std::unique_ptr<navenv::VecEnv> env_;
  std::unique_ptr<navenv::StepBuffers> buffers_;
  std::vector<float> actions_;
  std::deque<int> queue_;
};

/// A navenv-server's envs through protocol::Client. close() ends the session (the server takes
/// the next client) but keeps the mapping while views of it exist (this object lives as long).
class Remote final : public Core {
 public:
  Remote(const std::string& name, double timeout_s) {
    proto::ClientOptions o;
    o.connect_timeout = timeout_arg("timeout", timeout_s);
    o.request_timeout = o.connect_timeout;
    o.interrupt = check_signals;
    guard([&] {
      py::gil_scoped_release nogil;
      client_ = std::make_unique<proto::Client>(name, o);
    });
    num_envs_ = client_->num_envs();
    obs_dim_ = client_->obs_dim();
    action_dim_ = client_->action_dim();
    for (int g = 0; g < client_->num_groups(); ++g)
      groups_.emplace_back(client_->group(g).first, client_->group(g).count);
    spec_json_ = client_->spec().dump();
    disabled_ = client_->spec().value("autoreset", "") == "disabled";
  }

  bool contiguous() const override { return client_->num_groups() == 1; }

  py::dict fields(int g, py::handle self) override {
    if (g == -1) {
      if (client_->num_groups() != 1)
        throw std::runtime_error("navenv: the server's envs are in " +
                                 std::to_string(client_->num_groups()) +
                                 " groups: no one view of all envs");
      g = 0;
    }
    check_group(g);
    return field_views(client_->group(g), self);
  }

  void reset(std::optional<std::uint64_t> seed) override {
    Call call(*this, "reset()");
    check_open("reset()");
    check_idle("reset()");
    guard([&] {
      py::gil_scoped_release nogil;
      if (seed)
        client_->reset(*seed);
      else
        client_->reset();
    });
  }

  void reset_some(const ResetOps& ops, const Seeds& seeds) override {
    Call call(*this, "reset()");
    check_open("reset()");
    check_idle("reset()");
    check_reset_arrays(ops, seeds);
    client_->check_owner();  // before writing into the parent's segment
    for (int g = 0; g < client_->num_groups(); ++g) {
      const navenv::GroupArrays& v = client_->group(g);
      std::memcpy(v.reset_op, ops.data() + v.first, static_cast<std::size_t>(v.count));
      std::memcpy(v.reset_seed, seeds.data() + v.first,
                  sizeof(std::uint64_t) * static_cast<std::size_t>(v.count));
    }
    guard([&] {
      py::gil_scoped_release nogil;
      client_->reset_some();
    });
  }

  void step_all(const Actions& a) override {
    check_open("step()");
    check_idle("step()");
    check_shape(a, num_envs_, action_dim_, "step()");
    check_finite(a.data(), 0, num_envs_);
    client_->check_owner();
    for (int g = 0; g < client_->num_groups(); ++g) check_not_ended(client_->group(g));
    for (int g = 0; g < client_->num_groups(); ++g) {
      const navenv::GroupArrays& v = client_->group(g);
      std::memcpy(v.actions, a.data() + static_cast<std::ptrdiff_t>(v.first) * action_dim_,
                  sizeof(float) * static_cast<std::size_t>(v.count) * action_dim_);
    }
    guard([&] {
      py::gil_scoped_release nogil;
      client_->step();
    });
  }

  void send(int g, const Actions& a) override {
    Call call(*this, "send()");
    check_open("send()");
    check_group(g);
    client_->check_owner();
    const navenv::GroupArrays& v = client_->group(g);
    if (client_->in_flight(g))
      throw std::runtime_error("navenv: send(): group " + std::to_string(g) +
                               " is already in flight (recv() it first)");
    check_shape(a, v.count, action_dim_, "send()");
    check_finite(a.data(), v.first, v.count);
    check_not_ended(v);
    std::memcpy(v.actions, a.data(),
                sizeof(float) * static_cast<std::size_t>(v.count) * action_dim_);
    guard([&] { client_->submit_step(g); });
    pending_ = static_cast<std::size_t>(client_->pending());
  }

  int recv() override {
    Call call(*this, "recv()");
    check_open("recv()");
    if (client_->pending() == 0) throw std::runtime_error("navenv: recv() with no group in flight");
    int g = -1;
    guard([&] {
      py::gil_scoped_release nogil;
      g = client_->collect();
    });
    return g;
  }

  void close() override {
    Call call(*this, "close()");
    if (closed_) return;
    closed_ = true;
    pending_ = 0;
    end_session();
  }

 private:
  // Actions are checked here, not by the server, so that the message names the env at once.
  void check_finite(const float* a, int first, int count) const {
    try {
      navenv::check_finite_actions(first, count, a, action_dim_);
    } catch (const std::invalid_argument& e) {
      throw py::value_error(e.what());
    }
  }

  // Autoreset disabled: the server refuses to step an ended env, but only in that env's group,
  // so a step of several groups is refused here, before any group moves (VecEnv's message).
  void check_not_ended(const navenv::GroupArrays& v) const {
    if (!disabled_) return;
    for (int i = 0; i < v.count; ++i)
      if (v.out.terminated[i] || v.out.truncated[i])
        throw py::value_error("env " + std::to_string(v.first + i) +
                              ": its episode has ended and autoreset is disabled; reset it first "
                              "(reset_mask); step refused");
  }

  // Ends the session (a forked child's copy only forgets it: protocol::Client). Ctrl-C in
  // its wait for the server to free the slot goes on as KeyboardInterrupt.
  void end_session() {
    py::gil_scoped_release nogil;
    try {
      client_->close();
    } catch (const py::error_already_set&) {
      throw;
    } catch (const std::exception&) {
      // The server is gone: nothing to release.
    }
  }

  // A refused request is the caller's error (ValueError); a dead or silent server is a
  // ServerError, and the env is unusable after it. An interrupted wait (KeyboardInterrupt) left
  // requests of unknown fate: the session is ended and the env unusable too.
  template <class F>
  void guard(F&& f) {
    if (!broken_.empty()) raise_server_error(broken_);
    std::string server_error, request_error;
    try {
      f();
    } catch (const proto::ServerError& e) {
      server_error = e.what();
    } catch (const proto::RequestError& e) {
      request_error = e.what();
    } catch (const py::error_already_set&) {
      if (client_) {
        broken_ = "navenv server '" + client_->name() +
                  "': a wait for it was interrupted; this env's session is ended (connect again)";
        pending_ = 0;
        end_session();
      }
      throw;
    }
    if (!server_error.empty()) {
      broken_ = server_error;
      pending_ = 0;
      raise_server_error(server_error);
    }
    if (!request_error.empty()) throw py::value_error(request_error);
    if (client_) pending_ = static_cast<std::size_t>(client_->pending());
  }

  std::unique_ptr<proto::Client> client_;
  std::string broken_;
  bool disabled_ = false;  // the server's autoreset mode is disabled
};

/// util::ChildProcess for navenv.spawn_server: the one child helper (dies with its parent).
class Child {
 public:
  Child(const std::string& binary, const std::vector<std::string>& args,
        const std::string& log_file) {
    navenv::SpawnOptions o;
    if (!log_file.empty()) o.log_file = log_file;
    o.truncate_log = true;
    p_ = navenv::ChildProcess::spawn(binary, args, o);
  }
  int pid() const { return p_.pid(); }
  bool running() { return p_.running(); }
  // The exit text ("exited with status 1", "was killed by signal Killed") or None.
  std::optional<std::string> poll() {
    if (auto s = p_.try_wait()) return s->text();
    return std::nullopt;
  }
  bool owned() const { return p_.owned(); }
  // Ctrl-C meanwhile: the child is killed and reaped, then KeyboardInterrupt goes on.
  std::string stop(double timeout_s) {
    const std::chrono::milliseconds timeout = timeout_arg("timeout", timeout_s);
    py::gil_scoped_release nogil;
    return p_.stop(timeout, check_signals).text();
  }
  void signal(int sig) const { p_.signal(sig); }

 private:
  navenv::ChildProcess p_;
};

// Fresh copies of C-contiguous arrays of `rows` rows; with a mask, the rows where it is false
// zeroed. copy=True's results in one call each: a numpy call per array, or numpy's masked
// assignment, costs more than the copying (docs/performance.md, Python).
py::tuple copies(const py::tuple& arrays, std::size_t rows, const bool* mask) {
  py::tuple out(arrays.size());
  std::size_t k = 0;
  for (const py::handle h : arrays) {
    const py::array a = rows_array(h, rows, "copies");
    py::array c(a.dtype(), std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
    const auto bytes = static_cast<std::size_t>(a.nbytes());
    const auto* src = static_cast<const char*>(a.data());
    auto* dst = static_cast<char*>(c.mutable_data());
    if (!mask) {
      std::memcpy(dst, src, bytes);
    } else {
      const std::size_t row = rows ? bytes / rows : 0;
      for (std::size_t i = 0; i < rows; ++i)
        if (mask[i])
          std::memcpy(dst + i * row, src + i * row, row);
        else
          std::memset(dst + i * row, 0, row);
    }
    out[k++] = c;
  }
  return out;
}

// True once server `name` of process `pid` has published a ready segment.
bool server_ready(const std::string& name, int pid) {
  std::optional<proto::Segment> seg = proto::Segment::open(name);
  if (!seg || seg->size() < sizeof(proto::StablePrefix)) return false;
  const proto::StablePrefix& p = seg->header().prefix;
  return p.server_pid == pid && p.state.load(std::memory_order_acquire) == proto::kReady;
}

}  // namespace

PYBIND11_MODULE(_env, m) {
  m.doc() = "navenv's C++ env and protocol client (use the navenv package, not this module)";
  m.attr("protocol_version") = proto::kProtocolVersion;
  m.attr("MAX_ENVS") = navenv::kMaxEnvs;  // num_envs of make_vec and navenv-server
  m.def("layout_hash", &proto::layout_hash, "fingerprint of the shared-memory layout");
  g_server_error = py::reinterpret_borrow<py::object>(
      PyErr_NewExceptionWithDoc("navenv._env.ServerError",
                                "A navenv server died, stopped answering, shut down or could not "
                                "be reached; the message names it.",
                                PyExc_RuntimeError, nullptr));
  m.attr("ServerError") = g_server_error;
  m.def(
      "step_fields",
      [] {
        py::list l;
#define NAVENV_X(name, type, width, info, meaning)                                                 \
  l.append(                                                                                        \
      py::make_tuple(#name, py::dtype::of<type>(),                                                 \
                     navenv::StepFieldWidth::width == navenv::StepFieldWidth::obs ? "obs" : "one", \
                     #info, meaning));
        NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
        return l;
      },
      "(name, dtype, width 'one' or 'obs', info, meaning) of every step field, in table order");
  m.def("shm_path", &proto::shm_path, "the segment file of server NAME");
  m.def(
      "check_timeout",
      [](const std::string& name, double seconds) {
        timeout_arg(name.c_str(), seconds);
        return seconds;
      },
      py::arg("name"), py::arg("seconds"),
      "seconds if it is a timeout navenv takes, in (0, 1e6]; else ValueError naming `name`");
  m.def("server_ready", &server_ready, py::arg("name"), py::arg("pid"));
  m.def(
      "copies",
      [](const py::tuple& arrays, py::ssize_t rows) {
        return copies(arrays, static_cast<std::size_t>(rows), nullptr);
      },
      py::arg("arrays"), py::arg("rows"), "fresh copies of C-contiguous arrays of `rows` rows");
  m.def(
      "masked_copies",
      [](const py::tuple& arrays, const py::array_t<bool, py::array::c_style>& mask) {
        return copies(arrays, static_cast<std::size_t>(mask.size()), mask.data());
      },
      py::arg("arrays"), py::arg("mask"),
      "fresh copies of the arrays with the rows where mask is false zeroed");
  m.def("remove_segment_if_server", &proto::Segment::remove_if_server, py::arg("name"),
        py::arg("pid"), "removes NAME's segment if server pid created it (a killed server's)");
  m.def(
      "server_args",
      [](std::string name, std::string dataset, std::optional<std::string> split,
         std::optional<std::string> order, std::optional<std::string> autoreset,
         std::optional<int> num_envs, std::optional<int> groups, std::optional<std::uint64_t> seed,
         std::optional<std::string> config, std::optional<int> threads, std::optional<int> cpu,
         std::optional<int> spin_us) {
        return proto::server_args({std::move(name), std::move(dataset), std::move(split),
                                   std::move(order), std::move(autoreset), num_envs, groups, seed,
                                   std::move(config), threads, cpu, spin_us});
      },
      py::arg("name"), py::arg("dataset"), py::kw_only(), py::arg("split") = py::none(),
      py::arg("order") = py::none(), py::arg("autoreset") = py::none(),
      py::arg("num_envs") = py::none(), py::arg("groups") = py::none(),
      py::arg("seed") = py::none(), py::arg("config") = py::none(), py::arg("threads") = py::none(),
      py::arg("cpu") = py::none(), py::arg("spin_us") = py::none(),
      "navenv-server's command line after the program (protocol/launch.hpp); None leaves a "
      "flag to the server's default");

  py::class_<StepResult>(m, "StepResult")
      .def(py::init<const py::tuple&, const py::tuple&, const py::tuple&, const py::tuple&,
                    const py::tuple&, const py::tuple&, const std::vector<int>&,
                    const std::vector<int>&, int, bool, const py::array&, const py::array&>(),
           py::arg("per_step"), py::arg("final"), py::arg("end"), py::arg("flags"),
           py::arg("info_names"), py::arg("end_names"), py::arg("step_only"), py::arg("reset"),
           py::arg("mode"), py::arg("copy"), py::arg("true_info"), py::arg("true_reset"))
      .def_property_readonly("rows", &StepResult::rows)
      .def("build", &StepResult::build,
           "(obs, rewards, terminations, truncations, infos) of the views as they are now");
  py::class_<Clip>(m, "Clip")
      .def(py::init<const py::array_t<float, py::array::c_style | py::array::forcecast>&,
                    const py::array_t<float, py::array::c_style | py::array::forcecast>&>(),
           py::arg("low"), py::arg("high"))
      .def("__call__", &Clip::operator(), py::arg("x"),
           "x clipped to [low, high] (a fresh array), or None where numpy must do it");

  py::class_<Core>(m, "Core")
      .def_property_readonly("num_envs", &Core::num_envs)
      .def_property_readonly("obs_dim", &Core::obs_dim)
      .def_property_readonly("action_dim", &Core::action_dim)
      .def_property_readonly("groups", &Core::groups)
      .def_property_readonly("spec_json", &Core::spec_json)
      .def_property_readonly("closed", &Core::closed)
      .def_property_readonly("pending", &Core::pending)
      .def_property_readonly("contiguous", &Core::contiguous)
      .def(
          "fields", [](py::object self, int g) { return self.cast<Core&>().fields(g, self); },
          py::arg("group"))
      .def("reset", &Core::reset, py::arg("seed") = py::none())
      .def("reset_some", &Core::reset_some, py::arg("ops"), py::arg("seeds"))
      .def("step", &Core::step, py::arg("actions"))
      .def("step_result", &Core::step_result, py::arg("actions"), py::arg("result"),
           "step(actions), then result.build() under the same claim")
      .def("send", &Core::send, py::arg("group"), py::arg("actions"))
      .def("recv", &Core::recv)
      .def("close", &Core::close)
      .def("enter", &Core::enter, py::arg("what"))
      .def("leave", &Core::leave);
  py::class_<InProcess, Core>(m, "InProcess")
      .def(py::init([](const std::string& dataset, int num_envs, int groups,
                       const std::string& split, const std::string& order, std::uint64_t seed,
                       const std::string& autoreset, const std::string& config_json,
                       const std::string& config_path) {
             // Bad files and values are the caller's input: ValueError with the C++ message.
             try {
               return std::make_unique<InProcess>(dataset, num_envs, groups, split, order, seed,
                                                  autoreset, config_json, config_path);
             } catch (const std::exception& e) {
               throw py::value_error(e.what());
             }
           }),
           py::arg("dataset"), py::arg("num_envs"), py::arg("groups"), py::arg("split"),
           py::arg("order"), py::arg("seed"), py::arg("autoreset"), py::arg("config_json"),
           py::arg("config_path"))
      .def_property_readonly("task_maps", &InProcess::task_maps);
  py::class_<Remote, Core>(m, "Remote")
      .def(py::init<const std::string&, double>(), py::arg("name"), py::arg("timeout"));
  py::class_<Child>(m, "Child")
      .def(py::init<const std::string&, const std::vector<std::string>&, const std::string&>(),
           py::arg("binary"), py::arg("args"), py::arg("log_file"))
      .def_property_readonly("pid", &Child::pid)
      .def_property_readonly("owned", &Child::owned)
      .def("running", &Child::running)
      .def("poll", &Child::poll)
      .def("stop", &Child::stop, py::arg("timeout"))
      .def("signal", &Child::signal, py::arg("sig"));
}
