// A rosbag (format 2.0) writer for the headless tool: the same file, byte
// for byte, that rosbag::Bag writes for the same calls (tests/ros_unit
// compare the two), at a fraction of the cost.
//
// Why not rosbag::Bag: it seeks to the end of the file twice per message
// (Bag::doWrite, "in case the previous operation was a read"), and glibc
// turns each fseeko on its read-write stream into fstat + lseek + a 4 KiB
// read, and flushes each message with its own write().  The default bag run
// (6000 messages in 1000 t0) spent 0.07 s of system time and ~0.03 s of
// user time on that: ~15 % of its wall time (docs/PERFORMANCE.md, "The
// bag").  Here a chunk is assembled in memory (records serialised in place)
// and written with one fwrite and one fflush when it closes, so what a
// SIGKILL leaves on disk is whole chunks, each with its index records, and
// `rosbag reindex` recovers them.
//
// The layout (http://wiki.ros.org/Bags/Format/2.0), as rosbag::Bag lays it:
//   "#ROSBAG V2.0\n", the bag header record padded to 4096 bytes (its
//   index_pos rewritten on close), then per chunk: a chunk record (the
//   connection record of each connection at its first message, then message
//   data records) followed by one index data record per connection in it;
//   on close the connection records and one chunk info record per chunk.
//   Record header fields in name order (rosbag builds them in a std::map).
// Nothing is allocated per message once the buffers have grown to the
// largest chunk; the chunk list grows by one entry a chunk.
#pragma once

#include <ros/message_traits.h>
#include <ros/serialization.h>
#include <ros/time.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace granular_drag {

// A bag that cannot be opened or written (the message names the file and
// says why: the C library's error text).
struct BagWriteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class BagWriter {
 public:
  enum class Compression { kNone, kLz4 };

  // Creates (truncates) `path` and writes the version line and the header.
  BagWriter(const std::string& path, Compression compression, uint32_t chunk_threshold);
  ~BagWriter();  // closes the bag if open; errors are lost: call close()
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  // Appends one message to the open chunk (opened by the first message);
  // the chunk is written once its records pass the threshold, as
  // rosbag::Bag does.  A topic keeps the type of its first message.
  template <class M>
  void write(const std::string& topic, const ros::Time& stamp, const M& msg) {
    namespace mt = ros::message_traits;
    const uint32_t conn =
        connection(topic, mt::DataType<M>::value(), mt::MD5Sum<M>::value(), mt::Definition<M>::value());
    const uint32_t len = ros::serialization::serializationLength(msg);
    ros::serialization::OStream s(beginMessage(conn, stamp, len), len);
    ros::serialization::serialize(s, msg);
    endMessage();
  }
  // Writes the open chunk (and its index records) to the file now and
  // flushes it to the kernel, so that a kill after it keeps it.
  void closeChunk();
  // Writes the open chunk, the connection and chunk info records and the
  // header's index position; throws BagWriteError on failure.
  void close();

  bool isOpen() const { return fd_ >= 0; }
  uint32_t chunkThreshold() const { return threshold_; }
  // Bytes in the file plus the open chunk's records.
  uint64_t size() const { return offset_ + chunk_.size(); }
  // Messages in the bag: those the file holds and those of the open chunk.
  size_t messages() const { return messages_; }

 private:
  static constexpr size_t kNone = ~size_t{0};
  struct Connection {
    std::string topic, type, md5sum, definition;
    std::vector<uint32_t> index;  // the open chunk's entries: sec, nsec, offset
    size_t recorded_in = kNone;   // the chunk holding its connection record
  };
  struct Chunk {
    uint64_t pos;
    ros::Time start, end;
    std::vector<uint32_t> counts;  // conn, count of each connection in it, by id
  };
  uint32_t connection(const std::string& topic, const char* type, const char* md5sum, const char* definition);
  uint8_t* beginMessage(uint32_t conn, const ros::Time& stamp, uint32_t len);
  void endMessage();
  // Writes the buffers to the file at its end; on failure truncates it back
  // to the last whole chunk, drops the open chunk and throws BagWriteError.
  void put(const uint8_t* a, size_t na, const uint8_t* b = nullptr, size_t nb = 0, const uint8_t* c = nullptr,
           size_t nc = 0);
  [[noreturn]] void fail(int err, const char* doing);
  void headerRecord(std::vector<uint8_t>& b, uint64_t index_pos) const;
  void connectionRecord(std::vector<uint8_t>& b, uint32_t conn) const;

  std::string path_;
  int fd_ = -1;
  Compression compression_;
  uint32_t threshold_;
  uint64_t offset_ = 0;       // bytes written to the file
  uint64_t good_offset_ = 0;  // the end of the last whole chunk and its index
  size_t messages_ = 0, messages_stored_ = 0;
  std::vector<Connection> conns_;
  std::vector<Chunk> chunks_;
  bool chunk_open_ = false;
  Chunk open_{};
  ros::Time stamp_;               // the message being written
  std::vector<uint8_t> chunk_;    // the open chunk's records
  std::vector<uint8_t> scratch_;  // records outside chunks
  std::vector<uint8_t> packed_;   // the open chunk, compressed
};

}  // namespace granular_drag
