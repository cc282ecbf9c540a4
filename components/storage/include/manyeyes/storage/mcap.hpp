#pragma once
// MCAP files (https://mcap.dev/spec, version 0): a writer that produces chunked, zstd-
// compressed files with message indexes, a summary (schemas, channels, statistics, chunk
// indexes, summary offsets), a footer and CRCs; and a reader that checks all of it and
// names the file and byte offset of anything wrong. No DDS here: payloads are bytes.
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace manyeyes::storage {

// A malformed, truncated or corrupt file: names the file and the byte offset.
class McapError : public std::runtime_error {
 public:
  McapError(const std::string& file, std::uint64_t offset, const std::string& what)
      : std::runtime_error(file + ": at byte " + std::to_string(offset) + ": " + what), file_(file), offset_(offset) {}
  const std::string& file() const { return file_; }
  std::uint64_t offset() const { return offset_; }

 private:
  std::string file_;
  std::uint64_t offset_;
};

// The 8 bytes an MCAP file begins and ends with.
constexpr std::uint8_t kMcapMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0);

struct Schema {
  std::uint16_t id = 0;
  std::string name;
  std::string encoding;  // "omgidl"
  std::string data;      // the IDL text
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  // "cdr"
  std::map<std::string, std::string> metadata;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;      // ns: when the recorder received it
  std::uint64_t publish_time = 0;  // ns: the writer's source timestamp
  std::vector<std::uint8_t> data;  // the CDR payload as received (with its encapsulation header)
};

struct ChunkIndex {
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::uint64_t chunk_start_offset = 0, chunk_length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::string compression;
  std::uint64_t compressed_size = 0, uncompressed_size = 0;
};

struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

struct WriterOptions {
  std::string profile = "";  // MCAP profile ("" = none; ros2 would be "ros2")
  std::string library = "manyeyes";
  std::size_t chunk_size = 4 << 20;  // uncompressed bytes per chunk
  // A chunk also closes when it spans this much log time, so a killed recorder loses at most
  // about this much of a slow stream.
  std::uint64_t chunk_duration_ns = 1'000'000'000;
  int zstd_level = 1;  // fast: frames are large and the recorder must keep up
  bool compress = true;
};

// Writes one MCAP file. Each completed chunk is flushed to disk as it closes, so a writer
// killed mid-run leaves every completed chunk readable (McapReader::recover rebuilds the
// summary).
class McapWriter {
 public:
  McapWriter(const std::string& path, WriterOptions options = {});
  ~McapWriter();  // closes if still open
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata);
  void write(const Message& m);
  void close();  // final chunk, data end, summary, footer

  std::uint64_t bytes_written() const { return offset_; }
  std::uint64_t uncompressed_bytes() const { return uncompressed_total_; }
  const Statistics& statistics() const { return stats_; }

 private:
  void put(const std::vector<std::uint8_t>& record);
  void flush_chunk();
  std::string path_;
  WriterOptions opt_;
  std::ofstream out_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  bool open_ = false;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<std::uint8_t> chunk_;  // uncompressed records of the open chunk
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_entries_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::vector<ChunkIndex> chunk_indexes_;
  Statistics stats_;
  std::uint64_t uncompressed_total_ = 0;
};

struct ReadResult {
  std::vector<Schema> schemas;
  std::vector<Channel> channels;
  Statistics statistics;
  std::vector<ChunkIndex> chunks;
  bool has_summary = false;
  std::uint64_t message_count = 0;   // messages read
  std::uint64_t readable_bytes = 0;  // where reading stopped (the file size when complete)
  std::uint64_t file_bytes = 0;
};

// Reads and checks an MCAP file: magic, record framing, every CRC, chunk decompression,
// message indexes against the chunk contents, the summary against the data. Every problem is
// a McapError naming the file and byte offset.
class McapReader {
 public:
  explicit McapReader(std::string path);
  // Visits every message in file order. With `require_summary` a file without one (a killed
  // recorder's) is an error; otherwise its complete chunks are read and a trailing partial
  // record is an error only if `strict`.
  ReadResult read(const std::function<void(const Message&, const Channel&, const Schema*)>& on_message,
                  bool require_summary = true, bool strict = true);
  // Rebuilds a closed file from the complete chunks of an unclosed (or damaged) one; returns
  // the byte offset where the readable data ended.
  static std::uint64_t recover(const std::string& damaged, const std::string& out, Statistics* stats = nullptr);

 private:
  std::string path_;
};

}  // namespace manyeyes::storage
