#pragma once
// A small reader of the protobuf wire format (https://protobuf.dev/programming-guides/encoding/):
// enough to walk TensorFlow's messages (BundleEntryProto, TensorProto, GraphDef, SavedModel)
// field by field without generated code. Only the wire types protobuf 3 writes are accepted
// (VARINT, I64, LEN, I32); groups are a format error.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace cnnsvo::tf {

enum class WireType : std::uint8_t { Varint = 0, Fixed64 = 1, Bytes = 2, Fixed32 = 5 };

struct WireField {
  std::uint32_t number = 0;
  WireType type = WireType::Varint;
  std::uint64_t value = 0;  // Varint, Fixed64, Fixed32 (the raw bits)
  std::string_view bytes;   // Bytes: the payload (a string, a message or a packed array)
};

// Iterates the fields of one message. `source` names the file and the message for errors
// (InputError: "file: message field 3: expected ...").
class WireReader {
 public:
  WireReader(std::string_view message, std::string source);
  // Reads the next field into `field`; false at the end of the message. Throws InputError on a
  // truncated varint, a length beyond the message or an unsupported wire type.
  bool next(WireField& field);
  const std::string& source() const { return source_; }

 private:
  std::uint64_t readVarint(const char* what);
  std::string_view data_;
  std::size_t pos_ = 0;
  std::string source_;
};

// Reads one varint starting at `pos` of `data` (advancing `pos`); throws InputError naming
// `source` when it runs past the end or beyond 10 bytes.
std::uint64_t readVarint(std::string_view data, std::size_t& pos, const std::string& source);

// A repeated scalar field may come packed (one Bytes field) or as single fields; these append
// the values of either form. Throws InputError on a packed array of the wrong length.
void appendVarints(const WireField& field, std::vector<std::uint64_t>& out, const std::string& source);
void appendFixed32(const WireField& field, std::vector<std::uint32_t>& out, const std::string& source);
void appendFixed64(const WireField& field, std::vector<std::uint64_t>& out, const std::string& source);

// Throws InputError unless `field` has wire type `type` (a message field of the wrong kind).
void expectWireType(const WireField& field, WireType type, const std::string& source);

}  // namespace cnnsvo::tf
