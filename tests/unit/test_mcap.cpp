#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "manyeyes/storage/mcap.hpp"

using namespace manyeyes::storage;
namespace fs = std::filesystem;

namespace {

std::string tmp(const std::string& name) {
  return (fs::temp_directory_path() / ("manyeyes_mcap_" + name + ".mcap")).string();
}

// Two channels, `n` messages each, payloads of varied size; small chunks so there are many.
Statistics write_messages(McapWriter& w, int n) {
  const auto s1 = w.add_schema("CameraFrame", "omgidl", "struct CameraFrame { unsigned long camera_id; };");
  const auto s2 = w.add_schema("Alarm", "omgidl", "struct Alarm { string kind; };");
  const auto c1 = w.add_channel(s1, "manyeyes/camera/0/frame", "cdr", {{"qos_profile", "camera_frame.writer"}});
  const auto c2 = w.add_channel(s2, "manyeyes/alarms", "cdr", {});
  std::mt19937 rng(1);
  for (int i = 0; i < n; ++i) {
    Message m;
    m.channel_id = i % 2 ? c2 : c1;
    m.sequence = static_cast<std::uint32_t>(i);
    m.log_time = 1000 + 10 * static_cast<std::uint64_t>(i);
    m.publish_time = m.log_time - 3;
    m.data.resize(50 + rng() % 900);
    for (auto& b : m.data) b = static_cast<std::uint8_t>(rng());
    w.write(m);
  }
  return w.statistics();
}

Statistics write_sample(const std::string& path, int n, bool close = true) {
  WriterOptions opt;
  opt.chunk_size = 4096;
  if (close) {
    McapWriter w(path, opt);
    write_messages(w, n);
    w.close();
    return w.statistics();
  }
  // Not closed, as a killed recorder leaves the file: a child process writes and ends with
  // _exit, no destructor runs; its statistics come back through a pipe.
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe");
  const pid_t pid = fork();
  if (pid == 0) {
    ::close(fds[0]);
    McapWriter w(path, opt);
    const Statistics st = write_messages(w, n);
    const std::uint64_t count = st.message_count;
    const auto written = ::write(fds[1], &count, sizeof count);
    _exit(written == sizeof count ? 0 : 1);
  }
  ::close(fds[1]);
  std::uint64_t count = 0;
  const auto got = ::read(fds[0], &count, sizeof count);
  ::close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (got != sizeof count || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("the writing child process failed");
  Statistics st;
  st.message_count = count;
  return st;
}

void flip_byte(const std::string& path, std::uint64_t at) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(at));
  char c;
  f.read(&c, 1);
  c = static_cast<char>(c ^ 0x5A);
  f.seekp(static_cast<std::streamoff>(at));
  f.write(&c, 1);
}

std::string expect_error(const std::string& path, bool require_summary = true) {
  try {
    McapReader(path).read(nullptr, require_summary);
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "read " << path << " without error";
  return "";
}

}  // namespace

TEST(Crc32, KnownValue) {
  const std::string s = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0xCBF43926u);
}

TEST(Mcap, RoundTripsEveryMessageAndTheSummary) {
  const auto path = tmp("roundtrip");
  const Statistics written = write_sample(path, 200);
  std::vector<Message> got;
  const ReadResult r = McapReader(path).read([&](const Message& m, const Channel& c, const Schema* s) {
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(s->encoding, "omgidl");
    EXPECT_EQ(c.message_encoding, "cdr");
    got.push_back(m);
  });
  ASSERT_EQ(got.size(), 200u);
  EXPECT_TRUE(r.has_summary);
  EXPECT_EQ(r.statistics.message_count, 200u);
  EXPECT_EQ(r.statistics.chunk_count, written.chunk_count);
  EXPECT_GT(r.statistics.chunk_count, 5u);
  EXPECT_EQ(r.chunks.size(), r.statistics.chunk_count);
  EXPECT_EQ(r.schemas.size(), 2u);
  ASSERT_EQ(r.channels.size(), 2u);
  EXPECT_EQ(r.channels[0].metadata.at("qos_profile"), "camera_frame.writer");
  for (int i = 0; i < 200; ++i) {
    EXPECT_EQ(got[i].sequence, static_cast<std::uint32_t>(i));
    EXPECT_EQ(got[i].log_time, 1000u + 10u * i);
    EXPECT_EQ(got[i].publish_time, got[i].log_time - 3);
  }
}

TEST(Mcap, NotAnMcapFile) {
  const auto path = tmp("notmcap");
  std::ofstream(path) << "this is a text file, not a recording\n";
  EXPECT_NE(expect_error(path).find("not an MCAP file"), std::string::npos);
}

TEST(Mcap, ACorruptChunkFailsItsCrcAndNamesTheOffset) {
  const auto path = tmp("crc");
  write_sample(path, 200);
  const ReadResult r = McapReader(path).read(nullptr);
  const auto& chunk = r.chunks.at(2);
  // a byte inside the third chunk's compressed data
  flip_byte(path, chunk.chunk_start_offset + chunk.chunk_length - 20);
  const std::string msg = expect_error(path);
  EXPECT_NE(msg.find("at byte " + std::to_string(chunk.chunk_start_offset)), std::string::npos) << msg;
  EXPECT_TRUE(msg.find("CRC mismatch") != std::string::npos || msg.find("decompress") != std::string::npos) << msg;
}

TEST(Mcap, ACorruptSummaryFailsTheSummaryCrc) {
  const auto path = tmp("summarycrc");
  write_sample(path, 50);
  const auto size = fs::file_size(path);
  flip_byte(path, size - 8 - 29 - 30);  // inside the summary offsets, before the footer
  const std::string msg = expect_error(path);
  EXPECT_FALSE(msg.empty());
}

TEST(Mcap, ATruncatedFileIsAnErrorUnlessRecovering) {
  const auto path = tmp("truncated");
  write_sample(path, 200);
  const auto size = fs::file_size(path);
  fs::resize_file(path, size / 2);
  const std::string msg = expect_error(path);
  EXPECT_TRUE(msg.find("truncated") != std::string::npos || msg.find("not closed") != std::string::npos) << msg;
  // the complete chunks before the cut are still readable
  std::size_t n = 0;
  const ReadResult r = McapReader(path).read([&](const Message&, const Channel&, const Schema*) { ++n; }, false, false);
  EXPECT_GT(n, 50u);
  EXPECT_LT(n, 200u);
  EXPECT_LE(r.readable_bytes, size / 2);
}

TEST(Mcap, AnUnclosedFileRecoversItsCompleteChunks) {
  const auto path = tmp("unclosed");
  const Statistics st = write_sample(path, 300, false);  // never closed: as after SIGKILL
  EXPECT_NE(expect_error(path).find("--recover"), std::string::npos);
  const auto fixed = tmp("recovered");
  Statistics rec;
  McapReader::recover(path, fixed, &rec);
  EXPECT_LE(rec.message_count, st.message_count);
  std::size_t n = 0;
  const ReadResult r = McapReader(fixed).read([&](const Message&, const Channel&, const Schema*) { ++n; });
  EXPECT_TRUE(r.has_summary);
  EXPECT_EQ(n, rec.message_count);
  EXPECT_GT(n, 200u);  // everything but the open chunk
  EXPECT_LT(n, 300u);
}

TEST(Mcap, AChannelWithAnUnknownSchemaIsAnError) {
  // hand-made: magic, a header, then a channel that refers to schema 7, never written
  const auto path2 = tmp("unknownschema2");
  {
    std::ofstream o(path2, std::ios::binary);
    const unsigned char magic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
    o.write(reinterpret_cast<const char*>(magic), 8);
    auto u64 = [&](std::uint64_t v) {
      for (int i = 0; i < 8; ++i) o.put(static_cast<char>(v >> (8 * i)));
    };
    auto u32 = [&](std::uint32_t v) {
      for (int i = 0; i < 4; ++i) o.put(static_cast<char>(v >> (8 * i)));
    };
    auto u16 = [&](std::uint16_t v) {
      o.put(static_cast<char>(v));
      o.put(static_cast<char>(v >> 8));
    };
    o.put(0x01);  // header: two empty strings
    u64(8);
    u32(0);
    u32(0);
    o.put(0x04);  // channel 1 -> schema 7, topic "t", encoding "cdr", empty metadata
    u64(2 + 2 + 4 + 1 + 4 + 3 + 4);
    u16(1);
    u16(7);
    u32(1);
    o.write("t", 1);
    u32(3);
    o.write("cdr", 3);
    u32(0);
  }
  const std::string msg = expect_error(path2);
  EXPECT_NE(msg.find("unknown schema 7"), std::string::npos) << msg;
}
