#include "granular_drag/ros/bag_writer.h"

#include <fcntl.h>
#include <roslz4/lz4s.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <numeric>

#include "granular_drag/io/file_checks.h"

namespace granular_drag {

namespace {

// Record ops and constants of the format (rosbag/constants.h).
constexpr uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpIndex = 0x04, kOpChunk = 0x05,
                  kOpChunkInfo = 0x06, kOpConnection = 0x07;
constexpr uint32_t kBagHeaderLength = 4096;  // the bag header record's header and padding
constexpr uint32_t kIndexVersion = 1, kChunkInfoVersion = 1;
constexpr char kVersionLine[] = "#ROSBAG V2.0\n";
constexpr uint64_t kHeaderPos = sizeof kVersionLine - 1;
constexpr int kLz4BlockSizeId = 6;  // rosbag's (lz4_stream.cpp)

// Little-endian fields, as the format has them (x86-64 and every host
// rosbag runs on).
void raw(std::vector<uint8_t>& b, const void* p, size_t n) {
  const auto* c = static_cast<const uint8_t*>(p);
  b.insert(b.end(), c, c + n);
}
void u32(std::vector<uint8_t>& b, uint32_t v) { raw(b, &v, 4); }
// One "name=value" field of a record header.
void field(std::vector<uint8_t>& b, const char* name, const void* value, size_t n) {
  const size_t k = std::strlen(name);
  u32(b, static_cast<uint32_t>(k + 1 + n));
  raw(b, name, k);
  b.push_back('=');
  raw(b, value, n);
}
void field(std::vector<uint8_t>& b, const char* name, uint8_t v) { field(b, name, &v, 1); }
void field(std::vector<uint8_t>& b, const char* name, uint32_t v) { field(b, name, &v, 4); }
void field(std::vector<uint8_t>& b, const char* name, uint64_t v) { field(b, name, &v, 8); }
void field(std::vector<uint8_t>& b, const char* name, const std::string& s) {
  field(b, name, s.data(), s.size());
}
void field(std::vector<uint8_t>& b, const char* name, const ros::Time& t) {
  const uint32_t v[2] = {t.sec, t.nsec};
  field(b, name, v, 8);
}
// A record header is its length and its fields, which callers write in name
// order; the length is patched in when the fields are done.
size_t openHeader(std::vector<uint8_t>& b) {
  u32(b, 0);
  return b.size();
}
void closeHeader(std::vector<uint8_t>& b, size_t at) {
  const auto n = static_cast<uint32_t>(b.size() - at);
  std::memcpy(b.data() + at - 4, &n, 4);
}

}  // namespace

BagWriter::BagWriter(const std::string& path, Compression compression, uint32_t chunk_threshold)
    : path_(path), compression_(compression), threshold_(chunk_threshold) {
  // a regular file, reached through no symbolic link and with no other
  // name, emptied only then; a FIFO fails at once (file_checks.h)
  try {
    fd_ = openOutputFd(path, "bag");
  } catch (const FileError& e) {
    throw BagWriteError(e.what());
  }
  scratch_.clear();
  raw(scratch_, kVersionLine, kHeaderPos);
  headerRecord(scratch_, 0);  // index_pos 0: unindexed until close()
  try {
    put(scratch_.data(), scratch_.size());
  } catch (...) {
    ::close(fd_);
    throw;
  }
  good_offset_ = offset_;
}

BagWriter::~BagWriter() {
  if (fd_ < 0) return;
  try {
    close();
  } catch (...) {
  }
  if (fd_ >= 0) ::close(fd_);  // close() failed: the file stays unindexed
}

uint32_t BagWriter::connection(const std::string& topic, const char* type, const char* md5sum,
                               const char* definition) {
  for (size_t i = 0; i < conns_.size(); ++i) {
    if (conns_[i].topic != topic) continue;
    if (conns_[i].type != type)
      throw BagWriteError("bag '" + path_ + "': topic '" + topic + "' holds " + conns_[i].type + ", not " +
                          type);
    return static_cast<uint32_t>(i);
  }
  Connection c;
  c.topic = topic;
  c.type = type;
  c.md5sum = md5sum;
  c.definition = definition;
  conns_.push_back(std::move(c));
  return static_cast<uint32_t>(conns_.size() - 1);
}

void BagWriter::connectionRecord(std::vector<uint8_t>& b, uint32_t conn) const {
  const Connection& c = conns_[conn];
  size_t h = openHeader(b);
  field(b, "conn", conn);
  field(b, "op", kOpConnection);
  field(b, "topic", c.topic);
  closeHeader(b, h);
  // the data: the connection header, written as a record header is
  h = openHeader(b);
  field(b, "md5sum", c.md5sum);
  field(b, "message_definition", c.definition);
  field(b, "type", c.type);
  closeHeader(b, h);
}

void BagWriter::headerRecord(std::vector<uint8_t>& b, uint64_t index_pos) const {
  const size_t h = openHeader(b);
  field(b, "chunk_count", static_cast<uint32_t>(chunks_.size()));
  field(b, "conn_count", static_cast<uint32_t>(conns_.size()));
  field(b, "index_pos", index_pos);
  field(b, "op", kOpBagHeader);
  closeHeader(b, h);
  const auto len = static_cast<uint32_t>(b.size() - h);
  const uint32_t pad = len < kBagHeaderLength ? kBagHeaderLength - len : 0;
  u32(b, pad);
  b.insert(b.end(), pad, ' ');
}

uint8_t* BagWriter::beginMessage(uint32_t conn, const ros::Time& stamp, uint32_t len) {
  if (fd_ < 0) throw BagWriteError("bag '" + path_ + "' is closed");
  if (stamp < ros::TIME_MIN)  // as rosbag::Bag refuses it (a stamp of 0 reads as "no time")
    throw BagWriteError("bag '" + path_ + "': a message stamped before ros::TIME_MIN");
  if (!chunk_open_) {
    chunk_open_ = true;
    open_.pos = offset_;
    open_.start = open_.end = stamp;
  }
  Connection& c = conns_[conn];
  if (c.recorded_in == kNone) {
    connectionRecord(chunk_, conn);
    c.recorded_in = chunks_.size();
  }
  const uint32_t entry[3] = {stamp.sec, stamp.nsec, static_cast<uint32_t>(chunk_.size())};
  c.index.insert(c.index.end(), entry, entry + 3);
  const size_t h = openHeader(chunk_);
  field(chunk_, "conn", conn);
  field(chunk_, "op", kOpMessage);
  field(chunk_, "time", stamp);
  closeHeader(chunk_, h);
  u32(chunk_, len);
  const size_t at = chunk_.size();
  chunk_.resize(at + len);
  stamp_ = stamp;
  ++messages_;
  return chunk_.data() + at;
}

void BagWriter::endMessage() {
  // the chunk's time range, updated as rosbag::Bag updates it
  if (stamp_ > open_.end)
    open_.end = stamp_;
  else if (stamp_ < open_.start)
    open_.start = stamp_;
  if (chunk_.size() > threshold_) closeChunk();
}

void BagWriter::closeChunk() {
  if (!chunk_open_) return;
  const uint8_t* data = chunk_.data();
  size_t n = chunk_.size();
  if (compression_ == Compression::kLz4) {
    // roslz4's frame, as rosbag's LZ4 stream writes it (block size 6)
    size_t cap = n + n / 64 + 1024;
    for (;;) {
      packed_.resize(cap);
      auto out = static_cast<unsigned>(cap);
      const int r =
          roslz4_buffToBuffCompress(reinterpret_cast<char*>(chunk_.data()), static_cast<unsigned>(n),
                                    reinterpret_cast<char*>(packed_.data()), &out, kLz4BlockSizeId);
      if (r == ROSLZ4_OK) {
        data = packed_.data();
        n = out;
        break;
      }
      if (r != ROSLZ4_OUTPUT_SMALL) fail(EINVAL, "compressing a chunk");
      cap *= 2;
    }
  }
  // the chunk record's header and data length
  scratch_.clear();
  size_t h = openHeader(scratch_);
  const char* kind = compression_ == Compression::kLz4 ? "lz4" : "none";
  field(scratch_, "compression", kind, std::strlen(kind));
  field(scratch_, "op", kOpChunk);
  field(scratch_, "size", static_cast<uint32_t>(chunk_.size()));
  closeHeader(scratch_, h);
  u32(scratch_, static_cast<uint32_t>(n));
  const size_t chunk_header = scratch_.size();
  // then one index record per connection in the chunk, by id; entries by
  // time (rosbag keeps them in a multiset, equal times in arrival order)
  open_.counts.clear();
  for (uint32_t id = 0; id < conns_.size(); ++id) {
    std::vector<uint32_t>& ix = conns_[id].index;
    if (ix.empty()) continue;
    const auto count = static_cast<uint32_t>(ix.size() / 3);
    auto before = [&ix](size_t a, size_t b) {
      return ix[3 * a] != ix[3 * b] ? ix[3 * a] < ix[3 * b] : ix[3 * a + 1] < ix[3 * b + 1];
    };
    bool sorted = true;
    for (size_t k = 1; k < count && sorted; ++k) sorted = !before(k, k - 1);
    if (!sorted) {  // stamps out of order: never from the rig, which stamps in sim time
      std::vector<size_t> order(count);
      std::iota(order.begin(), order.end(), size_t{0});
      std::stable_sort(order.begin(), order.end(), before);
      std::vector<uint32_t> s;
      for (size_t k : order) s.insert(s.end(), ix.begin() + 3 * k, ix.begin() + 3 * k + 3);
      ix.swap(s);
    }
    h = openHeader(scratch_);
    field(scratch_, "conn", id);
    field(scratch_, "count", count);
    field(scratch_, "op", kOpIndex);
    field(scratch_, "ver", kIndexVersion);
    closeHeader(scratch_, h);
    u32(scratch_, 12 * count);
    raw(scratch_, ix.data(), 4 * ix.size());
    open_.counts.push_back(id);
    open_.counts.push_back(count);
  }
  put(scratch_.data(), chunk_header, data, n, scratch_.data() + chunk_header, scratch_.size() - chunk_header);
  chunks_.push_back(open_);
  for (Connection& c : conns_) c.index.clear();
  chunk_.clear();
  chunk_open_ = false;
  good_offset_ = offset_;
  messages_stored_ = messages_;
}

void BagWriter::close() {
  if (fd_ < 0) return;
  closeChunk();
  const uint64_t index_pos = offset_;
  scratch_.clear();
  for (uint32_t id = 0; id < conns_.size(); ++id) connectionRecord(scratch_, id);
  for (const Chunk& c : chunks_) {
    const size_t h = openHeader(scratch_);
    field(scratch_, "chunk_pos", c.pos);
    field(scratch_, "count", static_cast<uint32_t>(c.counts.size() / 2));
    field(scratch_, "end_time", c.end);
    field(scratch_, "op", kOpChunkInfo);
    field(scratch_, "start_time", c.start);
    field(scratch_, "ver", kChunkInfoVersion);
    closeHeader(scratch_, h);
    u32(scratch_, static_cast<uint32_t>(4 * c.counts.size()));
    raw(scratch_, c.counts.data(), 4 * c.counts.size());
  }
  put(scratch_.data(), scratch_.size());
  // the header, now with the index's position (the same length as before)
  scratch_.clear();
  headerRecord(scratch_, index_pos);
  const ssize_t w = ::pwrite(fd_, scratch_.data(), scratch_.size(), static_cast<off_t>(kHeaderPos));
  if (w != static_cast<ssize_t>(scratch_.size())) fail(w < 0 ? errno : EIO, "writing its header");
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0)
    throw BagWriteError("bag '" + path_ + "': closing it failed: " + std::strerror(errno));
}

void BagWriter::put(const uint8_t* a, size_t na, const uint8_t* b, size_t nb, const uint8_t* c, size_t nc) {
  iovec v[3] = {{const_cast<uint8_t*>(a), na}, {const_cast<uint8_t*>(b), nb}, {const_cast<uint8_t*>(c), nc}};
  int first = 0;
  size_t left = na + nb + nc;
  while (left > 0) {
    const ssize_t w = ::writev(fd_, v + first, 3 - first);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) fail(w < 0 ? errno : EIO, "writing it");
    offset_ += static_cast<uint64_t>(w);
    left -= static_cast<size_t>(w);
    // a short write: skip the buffers that went whole, then into the next
    auto done = static_cast<size_t>(w);
    while (first < 3 && done >= v[first].iov_len) done -= v[first++].iov_len;
    if (first < 3) {
      v[first].iov_base = static_cast<uint8_t*>(v[first].iov_base) + done;
      v[first].iov_len -= done;
    }
  }
}

void BagWriter::fail(int err, const char* doing) {
  // Back to the last whole chunk: the file then holds whole chunks only,
  // which close() can still index (or `rosbag reindex` recover), and the
  // failed chunk's messages are dropped.
  if (::ftruncate(fd_, static_cast<off_t>(good_offset_)) == 0 &&
      ::lseek(fd_, static_cast<off_t>(good_offset_), SEEK_SET) >= 0)
    offset_ = good_offset_;
  if (chunk_open_) {
    for (Connection& c : conns_) {
      c.index.clear();
      if (c.recorded_in == chunks_.size()) c.recorded_in = kNone;
    }
    chunk_.clear();
    chunk_open_ = false;
    messages_ = messages_stored_;
  }
  throw BagWriteError("bag '" + path_ + "': " + doing + " failed: " + std::strerror(err));
}

}  // namespace granular_drag
