#pragma once
/// @file
/// A ROS 1 bag (format 2.0) read record by record in file order, without its
/// index. rosbag_storage needs the index that a recorder writes last, at
/// close: a recording cut off mid-message (a recorder that crashed, a copy
/// that stopped) has none, and rosbag_storage refuses it whole. This reader
/// delivers every message whose record is complete before the cut, so that
/// no readable data is lost; what the cut cost is reported in `damage()`.
///
/// The format (http://wiki.ros.org/Bags/Format/2.0): after the line
/// "#ROSBAG V2.0", records of [header length, header fields "name=value",
/// data length, data]. Messages (op 0x02) and the connections they refer to
/// (op 0x07) sit inside chunk records (op 0x05), stored uncompressed, bz2 or
/// lz4; the index records (0x04, 0x06) and the bag header (0x03) are skipped.
/// rosbag_storage is still the reader of every bag it can open: this one
/// is its fallback (perception/rosbag_reader.cc).

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace vigil::perception {

struct BagConnection {
  std::string topic;
  std::string datatype;  ///< e.g. "sensor_msgs/Image"
  std::string md5sum;
};

struct BagRecordMessage {
  std::uint32_t connection = 0;
  std::uint32_t sec = 0, nsec = 0;  ///< The time it was recorded.
  std::vector<std::uint8_t> data;   ///< The serialised message.
};

/// What could not be read, when the file ends before its last record does.
struct BagDamage {
  bool truncated = false;           ///< A record runs past the end of the file.
  std::uint64_t file_bytes = 0;
  std::uint64_t readable_bytes = 0;  ///< Up to the end of the last complete record.
  long lost_chunks = 0;              ///< Compressed chunks cut off (their messages are lost).
  long orphan_messages = 0;          ///< Messages of a connection never recorded: unreadable.
  std::string what;                  ///< One line: where it stops and why.
};

/// True when `file` starts with the line of a format 2.0 bag.
bool IsBagV2(const std::filesystem::path& file);

/// Checks, before rosbag_storage opens `file`, every length and offset it
/// would trust: each record's header and data lengths (within the file and
/// the caps), every record inside each chunk (uncompressed, or
/// decompressed here), the index position, each chunk-info record's chunk
/// position and each index record's message offsets. rosbag_storage sizes
/// buffers from these without checks (a corrupt header length aborted it
/// in an assertion) and follows the offsets blindly. Returns false when the
/// file ends inside a record (cut off: read it with BagRecordReader).
/// @throws InputError naming the file and the first corrupt record.
bool CheckBagStructure(const std::filesystem::path& file);

class BagRecordReader {
 public:
  /// @throws InputError when `file` is no format 2.0 bag.
  explicit BagRecordReader(const std::filesystem::path& file);

  /// The next complete message in file order; false at the end of the
  /// file or at the first record it does not hold whole (see damage()).
  /// @throws InputError for a record that is corrupt rather than cut
  /// (a length over `vigil --limit message_bytes`, a chunk that does not
  /// decompress).
  bool Next(BagRecordMessage& out);

  /// Back to the first record (connections seen and damage found stay known).
  void Rewind();

  /// The connections seen so far, by id.
  const std::map<std::uint32_t, BagConnection>& connections() const { return connections_; }
  const BagDamage& damage() const { return damage_; }

 private:
  struct Record {
    std::map<std::string, std::string> fields;
    std::vector<std::uint8_t> data;
  };
  /// Reads the record at the file position into r; false when the file
  /// ends inside it (then `partial_data` holds whatever data it has).
  bool ReadFileRecord(Record& r, std::vector<std::uint8_t>* partial_data);
  /// Parses the chunk buffer's next record; false at its end or cut.
  bool NextInChunk(Record& r);
  void Connection(const Record& r);
  void MarkCut(std::uint64_t at, const std::string& what);

  std::filesystem::path file_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::map<std::uint32_t, BagConnection> connections_;
  std::vector<std::uint8_t> chunk_;  // the current chunk's records, uncompressed
  size_t chunk_pos_ = 0;
  bool chunk_cut_ = false;  // the current chunk ends at the file's end
  bool ended_ = false;
  bool counted_ = false;  // a full pass has counted the damage
  BagDamage damage_;
};

}  // namespace vigil::perception
