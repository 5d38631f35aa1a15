/// NumPy .npy (format versions 1, 2 and 3): magic, a Python-literal header dict
/// {'descr': ..., 'fortran_order': ..., 'shape': ...}, then the raw array. Plain float arrays
/// N x 3/4/5 (x, y, z[, intensity[, extra]]) and structured arrays with named fields at any
/// offsets (padding included) are read.
#include <algorithm>
#include <cstring>
#include <string_view>
#include <utility>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/io/py_literal.h"

namespace ecml::io {
namespace {

constexpr std::uint64_t kMaxItemBytes = 1 << 20;
constexpr int kMaxDepth = 16;
using detail::PyValue;

/// One scalar type ("<f4", "|u1", ">i2", "|V4", ...).
struct NpyScalar {
  char kind = 'f';  ///< f, i, u, b (numeric) or anything else (opaque: padding, strings, ...)
  std::uint64_t size = 4;
  bool big_endian = false;
  bool numeric() const {
    return ((kind == 'f') && (size == 4 || size == 8)) ||
           ((kind == 'i' || kind == 'u') && (size == 1 || size == 2 || size == 4 || size == 8)) ||
           (kind == 'b' && size == 1);
  }
};

struct NpyField {
  std::string name;
  NpyScalar type;
  std::uint64_t offset = 0;
  std::uint64_t bytes = 0;  ///< whole field (subarrays included)
  bool scalar = true;       ///< not a subarray nor a nested struct
};

struct NpyDtype {
  bool structured = false;
  NpyScalar scalar;               ///< plain arrays
  std::vector<NpyField> fields;   ///< structured arrays
  std::uint64_t itemsize = 0;
};

NpyScalar ParseTypeString(const std::string& path, const std::string& text) {
  NpyScalar t;
  std::size_t i = 0;
  if (i < text.size() && (text[i] == '<' || text[i] == '>' || text[i] == '|' || text[i] == '=')) {
    t.big_endian = text[i] == '>';
    ++i;
  }
  if (i >= text.size()) Fail("file ", path, ": NumPy type '", text, "' is not understood");
  t.kind = text[i++];
  std::uint64_t size = 0;
  std::size_t digits = 0;
  while (i < text.size() && text[i] >= '0' && text[i] <= '9' && digits < 9) {
    size = size * 10 + static_cast<std::uint64_t>(text[i++] - '0');
    ++digits;
  }
  const bool datetime = (t.kind == 'M' || t.kind == 'm') && i < text.size() && text[i] == '[';
  if (digits == 0 || (i != text.size() && !datetime))
    Fail("file ", path, ": NumPy type '", text, "' is not understood");
  if (t.kind == 'U') size *= 4;  // UCS-4 characters
  if (size == 0 || size > kMaxItemBytes) Fail("file ", path, ": NumPy type '", text, "' has an absurd size");
  t.size = size;
  return t;
}

NpyDtype ParseDtype(const std::string& path, const PyValue& descr, int depth);

std::uint64_t ShapeElements(const std::string& path, const PyValue& shape) {
  std::uint64_t n = 1;
  std::vector<const PyValue*> dims;
  if (shape.kind == PyValue::Kind::kInt) dims.push_back(&shape);
  else if (shape.kind == PyValue::Kind::kTuple || shape.kind == PyValue::Kind::kList)
    for (const PyValue& d : shape.items) dims.push_back(&d);
  else Fail("file ", path, ": NumPy shape is not a tuple of integers");
  for (const PyValue* d : dims) {
    if (d->kind != PyValue::Kind::kInt || d->integer < 0) Fail("file ", path, ": NumPy shape has a bad dimension");
    if (!detail::MulOk(n, static_cast<std::uint64_t>(d->integer), &n) || n > (std::uint64_t{1} << 40))
      Fail("file ", path, ": NumPy shape is absurdly large");
  }
  return n;
}

/// A field's type (string, nested list/dict, or (type, shape) for subarrays): its size and kind.
NpyField ParseFieldType(const std::string& path, const std::string& name, const PyValue& format,
                        const PyValue* subshape, int depth) {
  NpyField f;
  f.name = name;
  if (format.kind == PyValue::Kind::kStr) {
    f.type = ParseTypeString(path, format.str);
    f.bytes = f.type.size;
  } else if (format.kind == PyValue::Kind::kTuple && format.items.size() == 2) {
    return ParseFieldType(path, name, format.items[0], &format.items[1], depth + 1);
  } else {
    const NpyDtype nested = ParseDtype(path, format, depth + 1);
    f.type.kind = 'V';
    f.bytes = nested.itemsize;
    f.scalar = false;
  }
  if (subshape) {
    const std::uint64_t elems = ShapeElements(path, *subshape);
    if (!detail::MulOk(f.bytes, elems, &f.bytes) || f.bytes > kMaxItemBytes)
      Fail("file ", path, ": NumPy field '", name, "' has an absurd size");
    if (elems != 1) f.scalar = false;
  }
  return f;
}

std::string FieldName(const std::string& path, const PyValue& v) {
  if (v.kind == PyValue::Kind::kStr) return v.str;
  // (title, name) pairs
  if (v.kind == PyValue::Kind::kTuple && v.items.size() == 2 && v.items[1].kind == PyValue::Kind::kStr)
    return v.items[1].str;
  Fail("file ", path, ": NumPy structured field has a name that is not a string");
}

void CheckLayout(const std::string& path, NpyDtype& dt) {
  if (dt.itemsize == 0 || dt.itemsize > kMaxItemBytes)
    Fail("file ", path, ": NumPy structured itemsize ", dt.itemsize, " is absurd");
  for (const NpyField& f : dt.fields)
    if (f.offset > dt.itemsize || f.bytes > dt.itemsize - f.offset)
      Fail("file ", path, ": NumPy field '", f.name, "' (offset ", f.offset, ", ", f.bytes,
           " bytes) lies outside the itemsize ", dt.itemsize);
}

NpyDtype ParseDtype(const std::string& path, const PyValue& descr, int depth) {
  if (depth > kMaxDepth) Fail("file ", path, ": NumPy dtype nested too deeply");
  NpyDtype dt;
  if (descr.kind == PyValue::Kind::kStr) {
    dt.scalar = ParseTypeString(path, descr.str);
    dt.itemsize = dt.scalar.size;
    return dt;
  }
  dt.structured = true;
  if (descr.kind == PyValue::Kind::kList) {
    // [('x', '<f4'), ('', '|V4'), ('rgb', '<u1', (3,)), ...]: packed in order.
    for (const PyValue& entry : descr.items) {
      if (entry.kind != PyValue::Kind::kTuple || entry.items.size() < 2 || entry.items.size() > 3)
        Fail("file ", path, ": NumPy descr entry is not a (name, type[, shape]) tuple");
      NpyField f = ParseFieldType(path, FieldName(path, entry.items[0]), entry.items[1],
                                  entry.items.size() == 3 ? &entry.items[2] : nullptr, depth);
      f.offset = dt.itemsize;
      dt.itemsize += f.bytes;
      if (dt.itemsize > kMaxItemBytes) Fail("file ", path, ": NumPy structured itemsize is absurd");
      if (!f.name.empty()) dt.fields.push_back(f);
    }
  } else if (descr.kind == PyValue::Kind::kDict) {
    // {'names': [...], 'formats': [...], 'offsets': [...], 'itemsize': N}
    const PyValue* names = descr.Get("names");
    const PyValue* formats = descr.Get("formats");
    const PyValue* offsets = descr.Get("offsets");
    const PyValue* itemsize = descr.Get("itemsize");
    if (!names || !formats || names->kind != PyValue::Kind::kList || formats->kind != PyValue::Kind::kList ||
        names->items.size() != formats->items.size())
      Fail("file ", path, ": NumPy dtype dict needs 'names' and 'formats' lists of equal length");
    if (offsets && (offsets->kind != PyValue::Kind::kList || offsets->items.size() != names->items.size()))
      Fail("file ", path, ": NumPy dtype dict has ", names->items.size(), " names but a different number of offsets");
    std::uint64_t end = 0, packed = 0;
    for (std::size_t k = 0; k < names->items.size(); ++k) {
      NpyField f = ParseFieldType(path, FieldName(path, names->items[k]), formats->items[k], nullptr, depth);
      if (offsets) {
        const PyValue& o = offsets->items[k];
        if (o.kind != PyValue::Kind::kInt || o.integer < 0 || static_cast<std::uint64_t>(o.integer) > kMaxItemBytes)
          Fail("file ", path, ": NumPy field '", f.name, "' has a bad offset");
        f.offset = static_cast<std::uint64_t>(o.integer);
      } else {
        f.offset = packed;
      }
      packed = f.offset + f.bytes;
      end = std::max(end, f.offset + f.bytes);
      if (!f.name.empty()) dt.fields.push_back(f);
    }
    dt.itemsize = end;
    if (itemsize) {
      if (itemsize->kind != PyValue::Kind::kInt || itemsize->integer <= 0)
        Fail("file ", path, ": NumPy dtype dict has a bad 'itemsize'");
      dt.itemsize = static_cast<std::uint64_t>(itemsize->integer);
    }
  } else {
    Fail("file ", path, ": NumPy 'descr' is neither a type string, a field list nor a dict");
  }
  CheckLayout(path, dt);
  return dt;
}

double LoadValue(const std::uint8_t* p, const NpyScalar& t) {
  std::uint8_t buf[8];
  std::memcpy(buf, p, t.size);
  if (t.big_endian)
    for (std::size_t a = 0, b = t.size - 1; a < b; ++a, --b) std::swap(buf[a], buf[b]);
  switch (t.kind) {
    case 'f': return t.size == 4 ? static_cast<double>(detail::LoadLE<float>(buf)) : detail::LoadLE<double>(buf);
    case 'i':
      switch (t.size) {
        case 1: return detail::LoadLE<std::int8_t>(buf);
        case 2: return detail::LoadLE<std::int16_t>(buf);
        case 4: return detail::LoadLE<std::int32_t>(buf);
        default: return static_cast<double>(detail::LoadLE<std::int64_t>(buf));
      }
    default:  // 'u' and 'b'
      switch (t.size) {
        case 1: return detail::LoadLE<std::uint8_t>(buf);
        case 2: return detail::LoadLE<std::uint16_t>(buf);
        case 4: return detail::LoadLE<std::uint32_t>(buf);
        default: return static_cast<double>(detail::LoadLE<std::uint64_t>(buf));
      }
  }
}

const NpyField* FindField(const NpyDtype& dt, std::initializer_list<const char*> names) {
  for (const char* name : names)
    for (const NpyField& f : dt.fields)
      if (detail::Lower(f.name) == name) return &f;
  return nullptr;
}

const NpyField* NumericField(const std::string& path, const NpyField* f) {
  if (f && (!f->scalar || !f->type.numeric()))
    Fail("file ", path, ": NumPy field '", f->name, "' is not a numeric scalar");
  return f;
}

}  // namespace

PointCloud ReadNpy(const std::string& path, const ReadLimits& limits) {
  const std::vector<std::uint8_t> bytes = detail::ReadFileBytes(path);
  static const char kMagic[] = "\x93NUMPY";
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 6) != 0)
    Fail("file ", path, ": wrong magic: not a NumPy .npy file");
  const int major = bytes[6];
  if (major < 1 || major > 3) Fail("file ", path, ": NumPy format version ", major, " is not supported (1-3)");
  const std::size_t len_bytes = major == 1 ? 2 : 4;
  if (bytes.size() < 8 + len_bytes) Fail("file ", path, ": truncated NumPy header");
  const std::uint64_t header_len =
      major == 1 ? detail::LoadLE<std::uint16_t>(bytes.data() + 8) : detail::LoadLE<std::uint32_t>(bytes.data() + 8);
  const std::uint64_t header_start = 8 + len_bytes;
  if (header_len > bytes.size() - header_start)
    Fail("file ", path, ": NumPy header claims ", header_len, " bytes but the file holds ",
         bytes.size() - header_start, " after the preamble (truncated)");
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()) + header_start, header_len);
  const PyValue header = detail::ParsePyLiteral(text, path);
  if (header.kind != PyValue::Kind::kDict) Fail("file ", path, ": NumPy header is not a dict");
  const PyValue* descr = header.Get("descr");
  const PyValue* fortran = header.Get("fortran_order");
  const PyValue* shape = header.Get("shape");
  if (!descr || !shape) Fail("file ", path, ": NumPy header lacks 'descr' or 'shape'");
  const bool fortran_order = fortran && fortran->kind == PyValue::Kind::kBool && fortran->boolean;
  const NpyDtype dt = ParseDtype(path, *descr, 0);
  const std::uint64_t elements = ShapeElements(path, *shape);
  std::uint64_t need = 0;
  if (!detail::MulOk(elements, dt.itemsize, &need)) Fail("file ", path, ": NumPy array is absurdly large");
  const std::uint64_t have = bytes.size() - header_start - header_len;
  if (have < need)
    Fail("file ", path, ": NumPy header promises ", elements, " items (", need, " bytes) but the file holds ", have,
         " bytes of data (truncated)");
  const std::uint8_t* data = bytes.data() + header_start + header_len;

  if (dt.structured) {
    const NpyField* x = NumericField(path, FindField(dt, {"x"}));
    const NpyField* y = NumericField(path, FindField(dt, {"y"}));
    const NpyField* z = NumericField(path, FindField(dt, {"z"}));
    const NpyField* in = NumericField(path, FindField(dt, {"intensity", "reflectance", "i"}));
    if (!x || !y || !z) {
      std::string names;
      for (const NpyField& f : dt.fields) names += (names.empty() ? "" : ", ") + f.name;
      Fail("file ", path, ": NumPy structured array lacks one of the fields x, y, z (it has: ", names, ")");
    }
    if (elements > limits.points())
      Fail("file ", path, ": absurd point count ", elements, detail::OverTheLimit(limits.points()));
    detail::CloudBuilder builder(elements, in != nullptr);
    for (std::uint64_t i = 0; i < elements; ++i) {
      const std::uint8_t* rec = data + i * dt.itemsize;
      builder.Add(LoadValue(rec + x->offset, x->type), LoadValue(rec + y->offset, y->type),
                  LoadValue(rec + z->offset, z->type), in ? LoadValue(rec + in->offset, in->type) : 0.0);
    }
    return builder.Take();
  }

  if (!dt.scalar.numeric()) Fail("file ", path, ": NumPy array of type '", descr->str, "' is not numeric");
  if (shape->kind != PyValue::Kind::kTuple || shape->items.size() != 2)
    Fail("file ", path, ": NumPy plain array must be 2-D N x 3, N x 4 or N x 5");
  const std::uint64_t rows = static_cast<std::uint64_t>(shape->items[0].integer);
  const std::uint64_t cols = static_cast<std::uint64_t>(shape->items[1].integer);
  if (cols < 3 || cols > 5)
    Fail("file ", path, ": NumPy array is N x ", cols, "; expected N x 3 (x, y, z), N x 4 (+ intensity) or N x 5");
  if (rows > limits.points()) Fail("file ", path, ": absurd point count ", rows, detail::OverTheLimit(limits.points()));
  const std::uint64_t size = dt.scalar.size;
  auto at = [&](std::uint64_t r, std::uint64_t c) {
    const std::uint64_t index = fortran_order ? c * rows + r : r * cols + c;
    return LoadValue(data + index * size, dt.scalar);
  };
  detail::CloudBuilder builder(rows, cols >= 4);
  for (std::uint64_t r = 0; r < rows; ++r) builder.Add(at(r, 0), at(r, 1), at(r, 2), cols >= 4 ? at(r, 3) : 0.0);
  return builder.Take();
}

}  // namespace ecml::io
