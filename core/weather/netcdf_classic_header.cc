#include "core/weather/netcdf_classic_header.h"

#include <netcdf.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <utility>
#include <vector>

namespace wxroute {
namespace {

using netcdf_internal::CheckClassicHeader;
using netcdf_internal::ClassicHeaderCheck;

constexpr uint64_t kMaxHeaderBytes = uint64_t{64} << 20;

StatusOr<uint64_t> CheckFile(const std::string& path) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (st.type() == std::filesystem::file_type::not_found) {
    return absl::NotFoundError(absl::StrFormat("NetCDF file '%s' not found", path));
  }
  if (ec) {
    return InvalidArgument("cannot access NetCDF file '%s': %s", path, ec.message());
  }
  if (std::filesystem::is_directory(st)) {
    return InvalidArgument("'%s' is a directory, not a NetCDF file", path);
  }
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return InvalidArgument("cannot access NetCDF file '%s': %s", path, ec.message());
  if (size == 0) return InvalidArgument("NetCDF file '%s' is empty (0 bytes)", path);
  return uint64_t(size);
}

std::string ReadPrefix(const std::string& path, uint64_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string buf(static_cast<size_t>(n), '\0');
  in.read(buf.data(), static_cast<std::streamsize>(n));
  buf.resize(static_cast<size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  return buf;
}

// Big-endian reads over a buffer, failing (not throwing) past its end.
class ByteCursor {
 public:
  explicit ByteCursor(const std::string& data) : data_(data) {}
  bool ReadU32(uint64_t* v) { return ReadBig(4, v); }
  bool ReadU64(uint64_t* v) { return ReadBig(8, v); }
  bool Skip(uint64_t n) {
    if (n > data_.size() - pos_) return false;
    pos_ += static_cast<size_t>(n);
    return true;
  }
  bool ReadText(uint64_t n, std::string* out) {
    if (n > data_.size() - pos_) return false;
    *out = data_.substr(pos_, static_cast<size_t>(n));
    pos_ += static_cast<size_t>(n);
    return true;
  }
  uint64_t remaining() const { return data_.size() - pos_; }

 private:
  bool ReadBig(int bytes, uint64_t* v) {
    if (data_.size() - pos_ < size_t(bytes)) return false;
    uint64_t r = 0;
    for (int i = 0; i < bytes; ++i) r = (r << 8) | static_cast<unsigned char>(data_[pos_ + i]);
    pos_ += size_t(bytes);
    *v = r;
    return true;
  }
  const std::string& data_;
  size_t pos_ = 0;
};

uint64_t ClassicTypeSize(uint64_t type, int version) {
  switch (type) {
    case NC_BYTE:
    case NC_CHAR:
      return 1;
    case NC_SHORT:
      return 2;
    case NC_INT:
    case NC_FLOAT:
      return 4;
    case NC_DOUBLE:
      return 8;
    default:
      break;
  }
  if (version == 5) {
    if (type == NC_UBYTE) return 1;
    if (type == NC_USHORT) return 2;
    if (type == NC_UINT) return 4;
    if (type == NC_INT64 || type == NC_UINT64) return 8;
  }
  return 0;
}

}  // namespace

namespace netcdf_internal {

// long: one function (122 lines) on purpose: it reads the header in the order the format
// specification lays it out (magic, numrecs, dim_list, gatt_list, var_list, then the data's
// extent), and its lambdas share the cursor, the version's count width and the "incomplete"
// versus "bad" outcome; split, each part would need all of them passed in.
ClassicHeaderCheck CheckClassicHeader(const std::string& buf) {
  ClassicHeaderCheck out;
  ByteCursor c(buf);
  const int version = static_cast<unsigned char>(buf[3]);
  bool name_too_long = false;
  auto incomplete = [&out, &name_too_long]() {
    if (name_too_long) {
      out.error = "a name longer than NC_MAX_NAME";
    } else {
      out.incomplete = true;
    }
    return out;
  };
  auto bad = [&out](std::string what) {
    out.error = std::move(what);
    return out;
  };
  auto read_count = [&](uint64_t* v) { return version == 5 ? c.ReadU64(v) : c.ReadU32(v); };
  auto read_name = [&](std::string* name) {
    uint64_t len = 0;
    if (!read_count(&len)) return false;
    if (len > 4 * NC_MAX_NAME) {
      name_too_long = true;
      return false;
    }
    if (!c.ReadText(len, name)) return false;
    return c.Skip((4 - len % 4) % 4);
  };
  c.Skip(4);
  uint64_t numrecs = 0;
  if (!read_count(&numrecs)) return incomplete();
  const bool streaming = version == 5 ? numrecs == ~uint64_t{0} : numrecs == 0xFFFFFFFFu;

  // dim_list
  uint64_t tag = 0, n = 0;
  if (!c.ReadU32(&tag) || !read_count(&n)) return incomplete();
  if (tag != 0x0A && !(tag == 0 && n == 0)) return bad("bad dimension list tag");
  if (n > c.remaining() / 8)
    return n > (uint64_t{1} << 32) ? bad("bad dimension count") : incomplete();
  std::vector<uint64_t> dim_len(static_cast<size_t>(n));
  for (uint64_t& len : dim_len) {
    std::string name;
    if (!read_name(&name) || !read_count(&len)) return incomplete();
  }
  // attribute lists
  auto skip_atts = [&]() -> int {  // 0 ok, 1 incomplete, 2 bad
    uint64_t atag = 0, natt = 0;
    if (!c.ReadU32(&atag) || !read_count(&natt)) return 1;
    if (atag != 0x0C && !(atag == 0 && natt == 0)) return 2;
    for (uint64_t i = 0; i < natt; ++i) {
      std::string name;
      uint64_t type = 0, nelems = 0;
      if (!read_name(&name) || !c.ReadU32(&type) || !read_count(&nelems)) return 1;
      const uint64_t size = ClassicTypeSize(type, version);
      if (size == 0) return 2;
      if (nelems > (uint64_t{1} << 40)) return 2;
      const uint64_t bytes = nelems * size;
      if (!c.Skip(bytes + (4 - bytes % 4) % 4)) return 1;
    }
    return 0;
  };
  if (int r = skip_atts(); r != 0) return r == 1 ? incomplete() : bad("bad global attribute list");

  // var_list
  if (!c.ReadU32(&tag) || !read_count(&n)) return incomplete();
  if (tag != 0x0B && !(tag == 0 && n == 0)) return bad("bad variable list tag");
  struct Var {
    uint64_t begin, bytes;  // bytes: one record's worth for record variables
    bool record;
  };
  std::vector<Var> vars;
  for (uint64_t i = 0; i < n; ++i) {
    std::string name;
    uint64_t ndims = 0;
    if (!read_name(&name) || !read_count(&ndims)) return incomplete();
    if (ndims > 1024) return bad("variable '" + name + "' has too many dimensions");
    uint64_t count = 1;
    bool record = false;
    for (uint64_t d = 0; d < ndims; ++d) {
      uint64_t id = 0;
      if (!read_count(&id)) return incomplete();
      if (id >= dim_len.size()) return bad("variable '" + name + "' has a bad dimension id");
      if (dim_len[id] == 0) {
        if (d != 0) return bad("variable '" + name + "' has the record dimension not first");
        record = true;
        continue;
      }
      if (count > (uint64_t{1} << 62) / dim_len[id])
        return bad("variable '" + name + "' is too large");
      count *= dim_len[id];
    }
    if (int r = skip_atts(); r != 0) {
      return r == 1 ? incomplete() : bad("bad attribute list of variable '" + name + "'");
    }
    uint64_t type = 0, vsize = 0, begin = 0;
    if (!c.ReadU32(&type) || !read_count(&vsize)) return incomplete();
    if (!(version == 1 ? c.ReadU32(&begin) : c.ReadU64(&begin))) return incomplete();
    const uint64_t size = ClassicTypeSize(type, version);
    if (size == 0) return bad("variable '" + name + "' has an unknown type");
    if (count > (uint64_t{1} << 60) / size) return bad("variable '" + name + "' is too large");
    vars.push_back({begin, count * size, record});
  }
  if (streaming) return out;
  const size_t nrec_vars =
      size_t(std::count_if(vars.begin(), vars.end(), [](const Var& v) { return v.record; }));
  uint64_t recsize = 0;
  for (const Var& v : vars) {
    if (v.record) recsize += nrec_vars == 1 ? v.bytes : v.bytes + (4 - v.bytes % 4) % 4;
  }
  for (const Var& v : vars) {
    uint64_t end = v.begin;
    if (!v.record) {
      end += v.bytes;
    } else if (numrecs > 0) {
      if (recsize > 0 && numrecs - 1 > (uint64_t{1} << 62) / recsize)
        return bad("too many records");
      end += (numrecs - 1) * recsize + v.bytes;
    }
    out.data_end = std::max(out.data_end, end);
  }
  return out;
}
}  // namespace netcdf_internal

StatusOr<NetcdfContainer> CheckNetcdfFileBeforeOpen(const std::string& path) {
  StatusOr<uint64_t> size = CheckFile(path);
  if (!size.ok()) return size.status();
  std::string head = ReadPrefix(path, std::min<uint64_t>(*size, uint64_t{1} << 20));
  const bool classic = head.size() >= 4 && head.compare(0, 3, "CDF") == 0 &&
                       (head[3] == 1 || head[3] == 2 || head[3] == 5);
  if (head.compare(0, 8, "\x89HDF\r\n\x1a\n") == 0) return NetcdfContainer::kHdf5;
  if (!classic) return NetcdfContainer::kUnknown;
  for (;;) {
    const ClassicHeaderCheck h = CheckClassicHeader(head);
    if (h.incomplete && head.size() < *size && head.size() < kMaxHeaderBytes) {
      head = ReadPrefix(path, std::min<uint64_t>(*size, uint64_t(head.size()) * 8));
      continue;
    }
    if (h.incomplete && head.size() < *size) {
      return InvalidArgument("NetCDF file '%s' has a corrupt header (longer than %d bytes)", path,
                             kMaxHeaderBytes);
    }
    if (h.incomplete) {
      return InvalidArgument(
          "NetCDF file '%s' is truncated: the file (%d bytes) ends inside its header", path, *size);
    }
    if (!h.error.empty()) {
      return InvalidArgument("NetCDF file '%s' has a corrupt header (%s)", path, h.error);
    }
    if (h.data_end > *size) {
      return InvalidArgument(
          "NetCDF file '%s' is truncated: its header puts the end of the data at byte %d but "
          "the file has only %d bytes",
          path, h.data_end, *size);
    }
    break;
  }
  return NetcdfContainer::kClassic;
}

}  // namespace wxroute
