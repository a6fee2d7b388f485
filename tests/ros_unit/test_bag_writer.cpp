// BagWriter against rosbag::Bag: the same calls give the same file, byte
// for byte, uncompressed and LZ4; rosbag reads back every message; a write
// that fails leaves whole chunks that close() indexes.
#include <geometry_msgs/TwistStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <std_msgs/String.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "granular_drag/StressGrid.h"
#include "granular_drag/ros/bag_writer.h"

namespace granular_drag {
namespace {

std::string tempPath(const std::string& name) {
  return ::testing::TempDir() + "gd_bag_writer_" + std::to_string(::getpid()) + "_" + name;
}

std::vector<char> bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// One scripted recording, played into either writer through `put(topic,
// stamp, msg)` and `close_chunk()`: three types on four topics, messages
// from 60 bytes to ~80 KB (past the threshold alone), chunks closed by the
// threshold and by hand, one stamp out of order.
template <class Put, class CloseChunk>
void script(Put put, CloseChunk close_chunk) {
  std_msgs::String scene;
  scene.data = "phi: 0.8\nseed: 1\n";
  put("scene", ros::TIME_MIN, scene);
  for (int k = 0; k < 400; ++k) {
    ros::Time t(k * 0.25 + 0.001);
    geometry_msgs::TwistStamped v;
    v.header.stamp = t;
    v.header.frame_id = "bed";
    v.twist.linear.x = 0.01 * k;
    v.twist.angular.z = -1e-3 * k;
    put("intruder/velocity", t, v);
    v.twist.linear.y = k;
    put("intruder/wrench", t, v);
    if (k % 50 == 49) {
      StressGrid g;
      g.header.stamp = t;
      g.nx = 55;
      g.ny = 20;
      for (int i = 0; i < 55 * 20 * 8; ++i) g.contact_xx.push_back(1e-3 * i + k);
      put("stress_grid", t, g);
    }
    if (k % 97 == 3) close_chunk();
    if (k == 123) put("intruder/velocity", ros::Time(k * 0.25 - 3.0), v);  // out of order
  }
}

void writeBoth(rosbag::compression::CompressionType rc, BagWriter::Compression gc, const std::string& a,
               const std::string& b, uint32_t threshold) {
  rosbag::Bag ref;
  ref.open(a, rosbag::bagmode::Write);
  ref.setCompression(rc);
  ref.setChunkThreshold(threshold);
  script([&](const std::string& t, const ros::Time& s, const auto& m) { ref.write(t, s, m); },
         [&] { ref.setChunkThreshold(threshold); });  // closes the open chunk
  ref.close();
  BagWriter w(b, gc, threshold);
  script([&](const std::string& t, const ros::Time& s, const auto& m) { w.write(t, s, m); },
         [&] { w.closeChunk(); });
  EXPECT_EQ(w.messages(), 1u + 800u + 8u + 1u);
  w.close();
  EXPECT_FALSE(w.isOpen());
}

// Every message rosbag reads from `path`, serialised: topic, stamp, bytes.
std::vector<std::string> readAll(const std::string& path) {
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  rosbag::View view(bag);
  std::vector<std::string> out;
  for (const rosbag::MessageInstance& m : view) {
    std::vector<uint8_t> buf(m.size());
    ros::serialization::OStream s(buf.data(), buf.size());
    m.write(s);
    out.push_back(m.getTopic() + " " + std::to_string(m.getTime().toNSec()) + " " +
                  std::string(buf.begin(), buf.end()));
  }
  return out;
}

TEST(BagWriter, SameBytesAsRosbagUncompressed) {
  for (uint32_t threshold : {0u, 4096u, 64u << 10, 768u << 10}) {
    const std::string a = tempPath("ref.bag"), b = tempPath("ours.bag");
    writeBoth(rosbag::compression::Uncompressed, BagWriter::Compression::kNone, a, b, threshold);
    const auto ra = bytes(a), rb = bytes(b);
    EXPECT_GT(ra.size(), 100000u);
    EXPECT_TRUE(ra == rb) << "threshold " << threshold << ": " << ra.size() << " bytes against " << rb.size();
    EXPECT_EQ(readAll(b).size(), 810u);
    std::remove(a.c_str());
    std::remove(b.c_str());
  }
}

TEST(BagWriter, SameBytesAsRosbagLz4) {
  const std::string a = tempPath("ref_lz4.bag"), b = tempPath("ours_lz4.bag");
  writeBoth(rosbag::compression::LZ4, BagWriter::Compression::kLz4, a, b, 64u << 10);
  const auto ra = bytes(a), rb = bytes(b);
  EXPECT_TRUE(ra == rb) << ra.size() << " bytes against " << rb.size();
  EXPECT_EQ(readAll(a), readAll(b));
  std::remove(a.c_str());
  std::remove(b.c_str());
}

TEST(BagWriter, RefusesWhatRosbagRefuses) {
  const std::string p = tempPath("refuse.bag");
  BagWriter w(p, BagWriter::Compression::kNone, 1024);
  std_msgs::String s;
  EXPECT_THROW(w.write("a", ros::Time(0), s), BagWriteError);  // before TIME_MIN
  w.write("a", ros::Time(1), s);
  geometry_msgs::TwistStamped v;
  EXPECT_THROW(w.write("a", ros::Time(2), v), BagWriteError);  // another type on a topic
  w.close();
  EXPECT_EQ(readAll(p).size(), 1u);
  EXPECT_THROW(w.write("a", ros::Time(3), s), BagWriteError);  // closed
  std::remove(p.c_str());
  try {
    BagWriter bad("/nonexistent/dir/x.bag", BagWriter::Compression::kNone, 1024);
    ADD_FAILURE() << "opened a bag in a missing folder";
  } catch (const BagWriteError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.bag"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
  for (const char* dev : {"/dev/full", "/dev/null"}) {  // a bag is rewritten in place: a regular file only
    try {
      BagWriter w2(dev, BagWriter::Compression::kNone, 1024);
      ADD_FAILURE() << "opened " << dev;
    } catch (const BagWriteError& e) {
      EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
    }
  }
}

// A full disk (RLIMIT_FSIZE, in a child): the failing chunk is dropped and
// the file cut back to the last whole chunk; once there is room again (the
// limit raised), close() indexes what is left, and rosbag reads exactly the
// messages the writer says it holds.  (The recorder keeps room for the
// index: bag_recorder.h.)
TEST(BagWriter, FailedWriteLeavesWholeChunksThatCloseIndexes) {
  const std::string p = tempPath("full.bag"), count = tempPath("full.count");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit rl{30000, RLIM_INFINITY};
    ::setrlimit(RLIMIT_FSIZE, &rl);
    int code = 1;
    try {
      BagWriter w(p, BagWriter::Compression::kNone, 2048);
      geometry_msgs::TwistStamped v;
      try {
        for (int k = 1; k < 100000; ++k) w.write("v", ros::Time(k), v);
      } catch (const BagWriteError& e) {
        code = std::string(e.what()).find("File too large") != std::string::npos ? 2 : 3;
      }
      if (code == 2 && w.size() > 30000) code = 5;  // not cut back
      rl.rlim_cur = RLIM_INFINITY;
      ::setrlimit(RLIMIT_FSIZE, &rl);
      const size_t n = w.messages();
      w.close();
      if (code == 2) {
        std::ofstream(count) << n;
        code = 0;
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
      code = 4;
    }
    ::_exit(code);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  size_t n = 0;
  std::ifstream(count) >> n;
  EXPECT_GT(n, 100u);
  EXPECT_EQ(readAll(p).size(), n);
  std::remove(p.c_str());
  std::remove(count.c_str());
}

}  // namespace
}  // namespace granular_drag
