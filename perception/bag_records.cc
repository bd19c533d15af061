#include "perception/bag_records.h"

#include <bzlib.h>
#include <roslz4/lz4s.h>

#include <algorithm>
#include <cstring>
#include <set>

#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::perception {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr size_t kMagicSize = sizeof(kMagic) - 1;
// A record header holds a handful of short fields; a connection's also its
// message definition (kilobytes). Longer is corruption, not data.
constexpr std::uint32_t kMaxHeaderBytes = 16u << 20;

enum Op : std::uint8_t { kMessageData = 0x02, kBagHeader = 0x03, kChunk = 0x05, kConnection = 0x07 };

std::uint32_t Le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

// The "name=value" fields of a record header (or of a connection's data).
bool ParseFields(const std::uint8_t* p, size_t n, std::map<std::string, std::string>& out) {
  size_t i = 0;
  while (i + 4 <= n) {
    const std::uint32_t len = Le32(p + i);
    i += 4;
    if (len > n - i) return false;
    const char* f = reinterpret_cast<const char*>(p + i);
    const char* eq = static_cast<const char*>(std::memchr(f, '=', len));
    if (!eq) return false;
    out[std::string(f, eq)] = std::string(eq + 1, f + len);
    i += len;
  }
  return i == n;
}

std::uint32_t FieldU32(const std::map<std::string, std::string>& fields, const char* name) {
  const auto f = fields.find(name);
  if (f == fields.end() || f->second.size() < 4) return 0;
  return Le32(reinterpret_cast<const std::uint8_t*>(f->second.data()));
}

std::string Field(const std::map<std::string, std::string>& fields, const char* name) {
  const auto f = fields.find(name);
  return f == fields.end() ? "" : f->second;
}

int OpOf(const std::map<std::string, std::string>& fields) {
  const auto f = fields.find("op");
  return f == fields.end() || f->second.size() != 1 ? -1 : static_cast<std::uint8_t>(f->second[0]);
}

// A compressed chunk's records (its header's "compression" and "size").
void Decompress(const fs::path& file, const std::map<std::string, std::string>& fields,
                std::vector<std::uint8_t>& data, std::vector<std::uint8_t>& out) {
  const std::string compression = Field(fields, "compression");
  const std::uint32_t size = FieldU32(fields, "size");
  RequireWithinLimit(size, Limits().message_bytes, "message_bytes", "uncompressed bytes of a chunk", file.string());
  out.resize(size);
  bool ok = false;
  unsigned int n = size;
  if (compression == "bz2") {
    ok = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out.data()), &n, reinterpret_cast<char*>(data.data()),
                                    static_cast<unsigned int>(data.size()), 0, 0) == BZ_OK;
  } else if (compression == "lz4") {
    ok = roslz4_buffToBuffDecompress(reinterpret_cast<char*>(data.data()), static_cast<unsigned int>(data.size()),
                                     reinterpret_cast<char*>(out.data()), &n) == ROSLZ4_OK;
  }
  if (!ok || n != size) {
    throw InputError(file.string() + ": a chunk compressed as '" + compression + "' does not decompress: the bag is corrupt");
  }
}

// The bytes a record's data takes. An index record (op 0x04, version 1)
// takes 12 bytes per entry whatever its data length says: rosbag_storage
// reads `count` entries and goes on from there, and bags written by early
// ROS releases declare 20 per entry (the embedded Hokuyo recording does).
std::uint32_t DataBytes(const std::map<std::string, std::string>& fields, std::uint32_t declared) {
  if (OpOf(fields) != 0x04) return declared;
  const std::uint64_t bytes = static_cast<std::uint64_t>(FieldU32(fields, "count")) * 12;
  return bytes > declared ? declared : static_cast<std::uint32_t>(bytes);
}

}  // namespace

bool IsBagV2(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char head[kMagicSize] = {};
  return in.read(head, kMagicSize) && std::memcmp(head, kMagic, kMagicSize) == 0;
}

bool CheckBagStructure(const fs::path& file) {
  RequireRegularFile(file);
  const std::uint64_t size = fs::file_size(file);
  std::ifstream in(file, std::ios::binary);
  if (!IsBagV2(file)) throw InputError(file.string() + ": not a ROS 1 bag of format 2.0");
  const auto corrupt = [&](std::uint64_t at, const std::string& what) {
    return InputError(file.string() + ": the record at byte " + std::to_string(at) + " " + what +
                      ": the bag is corrupt");
  };
  // Reads n bytes at `at`; false when the file ends first.
  const auto read = [&](std::uint64_t at, std::uint64_t n, std::vector<std::uint8_t>& out) {
    if (at > size || n > size - at) return false;
    out.resize(n);
    in.seekg(static_cast<std::streamoff>(at));
    return static_cast<bool>(in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(n)));
  };
  // Walks the records of a chunk; their offsets (from the chunk's start).
  const auto inner = [&](std::uint64_t chunk_at, const std::vector<std::uint8_t>& records) {
    std::set<std::uint32_t> offsets;
    size_t i = 0;
    while (i < records.size()) {
      std::map<std::string, std::string> fields;
      if (records.size() - i < 4) throw corrupt(chunk_at, "(a chunk) ends inside a record");
      const std::uint32_t header_len = Le32(records.data() + i);
      if (header_len > records.size() - i - 4 || records.size() - i - 4 - header_len < 4 ||
          !ParseFields(records.data() + i + 4, header_len, fields)) {
        throw corrupt(chunk_at, "(a chunk) holds a record whose header overruns it");
      }
      const std::uint32_t data_len = Le32(records.data() + i + 4 + header_len);
      if (data_len > records.size() - i - 8 - header_len) {
        throw corrupt(chunk_at, "(a chunk) holds a record whose data overruns it");
      }
      offsets.insert(static_cast<std::uint32_t>(i));
      i += 8 + static_cast<size_t>(header_len) + data_len;
    }
    return offsets;
  };
  std::set<std::uint64_t> records, chunks;
  std::vector<std::uint64_t> chunk_refs;  // chunk-info records' chunk positions
  std::uint64_t index_pos = 0;
  std::set<std::uint32_t> last_chunk;  // the record offsets of the last chunk
  std::vector<std::uint8_t> bytes, data;
  std::uint64_t at = kMagicSize;
  while (at < size) {
    if (!read(at, 4, bytes)) return false;
    const std::uint32_t header_len = Le32(bytes.data());
    if (header_len > kMaxHeaderBytes) {
      throw corrupt(at, "declares a header of " + std::to_string(header_len) + " bytes");
    }
    std::vector<std::uint8_t> header;
    if (!read(at + 4, header_len, header) || !read(at + 4 + header_len, 4, bytes)) return false;
    std::map<std::string, std::string> fields;
    if (!ParseFields(header.data(), header.size(), fields)) throw corrupt(at, "has a malformed header");
    const std::uint32_t data_len = DataBytes(fields, Le32(bytes.data()));
    RequireWithinLimit(data_len, Limits().message_bytes, "message_bytes",
                       "bytes of data in the record at byte " + std::to_string(at), file.string());
    const std::uint64_t data_at = at + 8 + header_len;
    if (data_len > size - data_at) return false;
    records.insert(at);
    switch (OpOf(fields)) {
      case kBagHeader:
        if (Field(fields, "index_pos").size() != 8) throw corrupt(at, "(the bag header) has no index position");
        std::memcpy(&index_pos, Field(fields, "index_pos").data(), 8);
        break;
      case kChunk: {
        chunks.insert(at);
        if (!read(data_at, data_len, data)) return false;
        if (Field(fields, "compression") == "none") {
          last_chunk = inner(at, data);
        } else {
          std::vector<std::uint8_t> plain;
          Decompress(file, fields, data, plain);
          last_chunk = inner(at, plain);
        }
        break;
      }
      case 0x04: {  // index data: (time, offset) per message of one connection in the last chunk
        const std::uint32_t count = FieldU32(fields, "count");
        if (static_cast<std::uint64_t>(count) * 12 != data_len) throw corrupt(at, "(an index) does not hold its count");
        if (!read(data_at, data_len, data)) return false;
        for (std::uint32_t k = 0; k < count; ++k) {
          if (!last_chunk.count(Le32(data.data() + 12 * k + 8))) {
            throw corrupt(at, "(an index) points between the records of its chunk");
          }
        }
        break;
      }
      case 0x06: {  // chunk info: the chunk's position, then (connection, count) pairs
        const std::string pos = Field(fields, "chunk_pos");
        if (pos.size() != 8 || static_cast<std::uint64_t>(FieldU32(fields, "count")) * 8 != data_len) {
          throw corrupt(at, "(a chunk info) is malformed");
        }
        std::uint64_t chunk_pos;
        std::memcpy(&chunk_pos, pos.data(), 8);
        chunk_refs.push_back(chunk_pos);
        break;
      }
      default:
        break;
    }
    at = data_at + data_len;
  }
  if (index_pos != 0 && !records.count(index_pos)) {
    // An index position past the end is a bag cut off after its chunks.
    if (index_pos >= size) return false;
    throw InputError(file.string() + ": the bag header's index position " + std::to_string(index_pos) +
                     " is not at a record: the bag is corrupt");
  }
  for (const std::uint64_t pos : chunk_refs) {
    if (!chunks.count(pos)) {
      throw InputError(file.string() + ": a chunk info points at byte " + std::to_string(pos) +
                       ", where no chunk starts: the bag is corrupt");
    }
  }
  return true;
}

BagRecordReader::BagRecordReader(const fs::path& file) : file_(file) {
  RequireRegularFile(file);
  size_ = fs::file_size(file);
  damage_.file_bytes = size_;
  in_.open(file, std::ios::binary);
  if (!IsBagV2(file) || !in_) throw InputError(file.string() + ": not a ROS 1 bag of format 2.0");
  damage_.readable_bytes = kMagicSize;
  Rewind();
}

void BagRecordReader::Rewind() {
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(kMagicSize));
  chunk_.clear();
  chunk_pos_ = 0;
  chunk_cut_ = false;
  ended_ = false;
}

void BagRecordReader::MarkCut(std::uint64_t at, const std::string& what) {
  damage_.truncated = true;
  damage_.what = file_.string() + ": the file ends at byte " + std::to_string(size_) + ", inside " + what +
                 " that starts at byte " + std::to_string(at) + "; every record before the cut was read";
  ended_ = true;
}

bool BagRecordReader::ReadFileRecord(Record& r, std::vector<std::uint8_t>* partial_data) {
  r.fields.clear();
  const std::uint64_t start = static_cast<std::uint64_t>(in_.tellg());
  const std::uint64_t left = size_ - start;
  if (left == 0) return false;  // the end, cleanly
  std::uint8_t len[4];
  if (left < 4 || !in_.read(reinterpret_cast<char*>(len), 4)) {
    MarkCut(start, "a record's header length");
    return false;
  }
  const std::uint32_t header_len = Le32(len);
  if (header_len > kMaxHeaderBytes) {
    throw InputError(file_.string() + ": a record at byte " + std::to_string(start) + " declares a header of " +
                     std::to_string(header_len) + " bytes: the bag is corrupt");
  }
  if (header_len > left - 4) {
    MarkCut(start, "a record's header");
    return false;
  }
  std::vector<std::uint8_t> header(header_len);
  in_.read(reinterpret_cast<char*>(header.data()), header_len);
  if (!ParseFields(header.data(), header.size(), r.fields)) {
    throw InputError(file_.string() + ": the record at byte " + std::to_string(start) +
                     " has a malformed header: the bag is corrupt");
  }
  const std::uint64_t after_header = start + 4 + header_len;
  if (size_ - after_header < 4 || !in_.read(reinterpret_cast<char*>(len), 4)) {
    MarkCut(after_header, "a record's data length");
    return false;
  }
  const std::uint32_t data_len = DataBytes(r.fields, Le32(len));
  RequireWithinLimit(data_len, Limits().message_bytes, "message_bytes",
                     "bytes of data in the record at byte " + std::to_string(start), file_.string());
  const std::uint64_t have = size_ - after_header - 4;
  if (data_len > have) {
    if (partial_data) {
      partial_data->resize(have);
      in_.read(reinterpret_cast<char*>(partial_data->data()), static_cast<std::streamsize>(have));
    }
    MarkCut(start, OpOf(r.fields) == kChunk ? "a chunk" : "a record");
    return false;
  }
  r.data.resize(data_len);
  in_.read(reinterpret_cast<char*>(r.data.data()), data_len);
  damage_.readable_bytes = std::max(damage_.readable_bytes, after_header + 4 + data_len);
  return true;
}

bool BagRecordReader::NextInChunk(Record& r) {
  const size_t left = chunk_.size() - chunk_pos_;
  if (left == 0) return false;
  const std::uint8_t* p = chunk_.data() + chunk_pos_;
  const auto cut = [&] {
    // Only a chunk the file cuts off may end inside a record.
    if (!chunk_cut_) {
      throw InputError(file_.string() + ": a chunk's records overrun the chunk: the bag is corrupt");
    }
    chunk_pos_ = chunk_.size();
    return false;
  };
  if (left < 4) return cut();
  const std::uint32_t header_len = Le32(p);
  if (header_len > left - 4) return cut();
  r.fields.clear();
  if (!ParseFields(p + 4, header_len, r.fields)) {
    throw InputError(file_.string() + ": a record in a chunk has a malformed header: the bag is corrupt");
  }
  if (left - 4 - header_len < 4) return cut();
  const std::uint32_t data_len = Le32(p + 4 + header_len);
  if (data_len > left - 8 - header_len) return cut();
  r.data.assign(p + 8 + header_len, p + 8 + header_len + data_len);
  chunk_pos_ += 8 + header_len + data_len;
  return true;
}

void BagRecordReader::Connection(const Record& r) {
  std::map<std::string, std::string> info;
  if (!ParseFields(r.data.data(), r.data.size(), info)) {
    throw InputError(file_.string() + ": a connection record is malformed: the bag is corrupt");
  }
  BagConnection c;
  c.topic = Field(r.fields, "topic");
  c.datatype = Field(info, "type");
  c.md5sum = Field(info, "md5sum");
  connections_[FieldU32(r.fields, "conn")] = std::move(c);
}

bool BagRecordReader::Next(BagRecordMessage& out) {
  Record r;
  while (true) {
    // Records of the current chunk first, then the file's next record.
    bool have = NextInChunk(r);
    if (!have) {
      if (ended_) {
        counted_ = true;  // a second pass counts nothing twice
        return false;
      }
      chunk_.clear();
      chunk_pos_ = 0;
      std::vector<std::uint8_t> partial;
      if (!ReadFileRecord(r, &partial)) {
        if (!damage_.truncated || OpOf(r.fields) != kChunk) {
          ended_ = counted_ = true;
          return false;
        }
        if (Field(r.fields, "compression") == "none") {
          chunk_ = std::move(partial);  // its complete records are readable
          chunk_cut_ = true;
        } else if (!counted_) {
          ++damage_.lost_chunks;
        }
        continue;
      }
      if (OpOf(r.fields) == kChunk) {
        const std::string compression = Field(r.fields, "compression");
        chunk_cut_ = false;
        if (compression == "none") {
          chunk_ = std::move(r.data);
        } else {
          Decompress(file_, r.fields, r.data, chunk_);
        }
        continue;
      }
    }
    switch (OpOf(r.fields)) {
      case kConnection:
        Connection(r);
        break;
      case kMessageData: {
        // A recorder that stopped mid-chunk leaves the chunk's length at 0,
        // so its messages follow as top-level records: read the same way.
        out.connection = FieldU32(r.fields, "conn");
        const std::string time = Field(r.fields, "time");
        if (time.size() != 8 || !connections_.count(out.connection)) {
          if (!counted_) ++damage_.orphan_messages;  // no connection: unreadable
          break;
        }
        out.sec = Le32(reinterpret_cast<const std::uint8_t*>(time.data()));
        out.nsec = Le32(reinterpret_cast<const std::uint8_t*>(time.data()) + 4);
        out.data = std::move(r.data);
        return true;
      }
      default:
        break;  // bag header, index and chunk-info records
    }
  }
}

}  // namespace vigil::perception
