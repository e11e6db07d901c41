#include "fb/types.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fb/blob.hpp"

namespace fb {

void contract_violation(const std::string &what) {
  std::fprintf(stderr, "followball: contract violation: %s\n", what.c_str());
  std::abort();
}

const char *errc_name(Errc e) {
  switch (e) {
  case Errc::ok:
    return "ok";
  case Errc::invalid_argument:
    return "invalid_argument";
  case Errc::not_found:
    return "not_found";
  case Errc::type_mismatch:
    return "type_mismatch";
  case Errc::full:
    return "full";
  case Errc::pool_exhausted:
    return "pool_exhausted";
  case Errc::too_large:
    return "too_large";
  case Errc::no_daemon:
    return "no_daemon";
  case Errc::version_mismatch:
    return "version_mismatch";
  case Errc::permission:
    return "permission";
  case Errc::exists:
    return "exists";
  case Errc::cycle:
    return "cycle";
  case Errc::removed:
    return "removed";
  case Errc::timeout:
    return "timeout";
  case Errc::refused:
    return "refused";
  case Errc::system:
    return "system";
  }
  return "?";
}

const char *type_name(Type t) {
  switch (t) {
  case Type::none:
    return "none";
  case Type::boolean:
    return "bool";
  case Type::int64:
    return "int";
  case Type::float64:
    return "double";
  case Type::string:
    return "string";
  case Type::vector:
    return "vector";
  case Type::blob:
    return "blob";
  }
  return "?";
}

Result<Type> parse_type(std::string_view s) {
  if (s == "bool" || s == "boolean")
    return Type::boolean;
  if (s == "int" || s == "int64")
    return Type::int64;
  if (s == "double" || s == "float64" || s == "float")
    return Type::float64;
  if (s == "string" || s == "str")
    return Type::string;
  if (s == "vector" || s == "vec")
    return Type::vector;
  if (s == "blob")
    return Type::blob;
  return Error{Errc::invalid_argument, "unknown type '" + std::string(s) +
                                           "': expected bool, int, double, string, vector or blob"};
}

std::uint32_t bytes_per_pixel(PixelFormat f) {
  switch (f) {
  case PixelFormat::bgr8:
  case PixelFormat::rgb8:
  case PixelFormat::hsv8:
    return 3;
  case PixelFormat::yuv422:
    return 2;
  case PixelFormat::gray8:
    return 1;
  default:
    return 0;
  }
}

Status validate_image(const BlobHeader &h, std::size_t bytes) {
  auto bad = [&](const std::string &what) {
    return Status{Errc::invalid_argument, "bad image header: " + what};
  };
  std::uint32_t bpp = bytes_per_pixel(h.format);
  if (!bpp)
    return bad("pixel format " + std::to_string(std::uint32_t(h.format)) +
               " is not an image format");
  if (h.width == 0 || h.width > 16384 || h.height == 0 || h.height > 16384)
    return bad(std::to_string(h.width) + "x" + std::to_string(h.height) +
               ": expected width and height in 1..16384");
  if (h.format == PixelFormat::yuv422 && h.width % 2)
    return bad("yuv422 width " + std::to_string(h.width) + " is odd");
  std::uint64_t row = std::uint64_t(h.width) * bpp;
  if (h.stride < row)
    return bad("stride " + std::to_string(h.stride) + " < width x " + std::to_string(bpp) + " = " +
               std::to_string(row));
  std::uint64_t need = std::uint64_t(h.stride) * h.height;
  if (need > h.size || h.size > bytes)
    return bad("stride x height = " + std::to_string(need) + " bytes, header.size " +
               std::to_string(h.size) + ", blob " + std::to_string(bytes) + " bytes");
  return {};
}

const char *pixel_format_name(PixelFormat f) {
  switch (f) {
  case PixelFormat::none:
    return "none";
  case PixelFormat::bgr8:
    return "bgr8";
  case PixelFormat::rgb8:
    return "rgb8";
  case PixelFormat::hsv8:
    return "hsv8";
  case PixelFormat::yuv422:
    return "yuv422";
  case PixelFormat::gray8:
    return "gray8";
  }
  return "?";
}

std::string printable(std::string_view s) {
  std::string out;
  for (unsigned char c : s) {
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    }
    if (out.size() > 80) {
      out += "...";
      break;
    }
  }
  return out;
}

Status validate_name(std::string_view name) {
  const char *why = name_problem(name);
  if (!why)
    return {};
  std::string what = why;
  if (what == "character") // name the first one
    for (char c : name)
      if (!name_char(c)) {
        what = std::string("character '") + printable(std::string_view(&c, 1)) + "'";
        break;
      }
  return Status{Errc::invalid_argument,
                "bad variable name '" + printable(name) + "': " + what +
                    " (expected 1-63 chars of [A-Za-z0-9_.-] in parts joined by '/')"};
}

Type type_of(const Value &v) {
  switch (v.index()) {
  case 1:
    return Type::boolean;
  case 2:
    return Type::int64;
  case 3:
    return Type::float64;
  case 4:
    return Type::string;
  case 5:
    return Type::vector;
  case 6:
    return Type::blob;
  default:
    return Type::none;
  }
}

static std::string fmt_double(double d) {
  if (std::isnan(d))
    return "nan";
  if (std::isinf(d))
    return d > 0 ? "inf" : "-inf";
  char b[64];
  auto r = std::to_chars(b, b + sizeof b, d); // shortest form that round-trips
  return std::string(b, r.ptr);
}

std::string to_string(const Value &v) {
  switch (v.index()) {
  case 1:
    return std::get<bool>(v) ? "true" : "false";
  case 2:
    return std::to_string(std::get<std::int64_t>(v));
  case 3:
    return fmt_double(std::get<double>(v));
  case 4:
    return std::get<std::string>(v);
  case 5: {
    std::string s = "[";
    const auto &vec = std::get<std::vector<double>>(v);
    for (std::size_t i = 0; i < vec.size(); ++i) {
      if (i)
        s += ",";
      std::string e = fmt_double(vec[i]);
      s += (e == "nan" || e == "inf" || e == "-inf") ? "null" : e;
    }
    return s + "]";
  }
  case 6:
    return "<blob " + std::to_string(std::get<BlobRef>(v).size) + " bytes>";
  default:
    return "";
  }
}

} // namespace fb
