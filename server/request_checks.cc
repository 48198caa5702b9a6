#include "server/request_checks.h"

#include <vector>

#include "absl/strings/str_format.h"
#include "google/protobuf/timestamp.pb.h"
#include "server/text_bytes.h"

namespace wxroute::server {
namespace {

// google.protobuf.Timestamp's range (RFC 3339 years 0001 to 9999), as TimeUtil has it.
constexpr int64_t kMinTimestampSeconds = -62135596800;  // 0001-01-01T00:00:00Z
constexpr int64_t kMaxTimestampSeconds = 253402300799;  // 9999-12-31T23:59:59Z

}  // namespace

absl::Status CheckTimestamps(const google::protobuf::Message& m, const std::string& prefix) {
  const google::protobuf::Reflection* r = m.GetReflection();
  std::vector<const google::protobuf::FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const google::protobuf::FieldDescriptor* f : fields) {
    if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) continue;
    const int n = f->is_repeated() ? r->FieldSize(m, f) : 1;
    for (int i = 0; i < n; ++i) {
      const google::protobuf::Message& sub =
          f->is_repeated() ? r->GetRepeatedMessage(m, f, i) : r->GetMessage(m, f);
      const std::string name =
          prefix + f->name() + (f->is_repeated() ? absl::StrFormat("[%d]", i) : "");
      if (f->message_type()->full_name() == "google.protobuf.Timestamp") {
        const auto& t = static_cast<const google::protobuf::Timestamp&>(sub);
        if (t.seconds() < kMinTimestampSeconds || t.seconds() > kMaxTimestampSeconds) {
          return absl::InvalidArgumentError(absl::StrFormat(
              "%s.seconds = %d is outside the allowed range %d to %d (0001-01-01T00:00:00Z to "
              "9999-12-31T23:59:59Z)",
              name, t.seconds(), kMinTimestampSeconds, kMaxTimestampSeconds));
        }
        if (t.nanos() < 0 || t.nanos() > 999'999'999) {
          return absl::InvalidArgumentError(absl::StrFormat(
              "%s.nanos = %d is outside the allowed range 0 to 999999999", name, t.nanos()));
        }
        continue;
      }
      if (absl::Status s = CheckTimestamps(sub, name + "."); !s.ok()) return s;
    }
  }
  return absl::OkStatus();
}

absl::Status CheckUtf8(const std::string& bytes, const std::string& what) {
  size_t bad = 0;
  if (IsValidUtf8(bytes, &bad)) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat(
      "%s is not valid UTF-8 text (byte 0x%02x at offset %d); send UTF-8 (or ASCII) text", what,
      static_cast<unsigned char>(bytes[bad]), bad));
}

}  // namespace wxroute::server
