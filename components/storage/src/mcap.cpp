#include "manyeyes/storage/mcap.hpp"

#include <zstd.h>

#include <array>
#include <cstring>

namespace manyeyes::storage {
namespace {

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Little-endian serialisation of MCAP's primitive types.
struct Out {
  std::vector<std::uint8_t> b;
  template <class T>
  void le(T v) {
    for (std::size_t i = 0; i < sizeof(T); ++i)
      b.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i)));
  }
  void u8(std::uint8_t v) { b.push_back(v); }
  void u16(std::uint16_t v) { le(v); }
  void u32(std::uint32_t v) { le(v); }
  void u64(std::uint64_t v) { le(v); }
  void raw(const void* p, std::size_t n) {
    const auto* c = static_cast<const std::uint8_t*>(p);
    b.insert(b.end(), c, c + n);
  }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  void string_map(const std::map<std::string, std::string>& m) {
    Out inner;
    for (const auto& [k, v] : m) {
      inner.str(k);
      inner.str(v);
    }
    u32(static_cast<std::uint32_t>(inner.b.size()));
    raw(inner.b.data(), inner.b.size());
  }
  void count_map(const std::map<std::uint16_t, std::uint64_t>& m) {
    u32(static_cast<std::uint32_t>(m.size() * 10));
    for (const auto& [k, v] : m) {
      u16(k);
      u64(v);
    }
  }
};

std::vector<std::uint8_t> record(std::uint8_t op, const Out& content) {
  Out r;
  r.u8(op);
  r.u64(content.b.size());
  r.raw(content.b.data(), content.b.size());
  return r.b;
}

Out schema_content(const Schema& s) {
  Out o;
  o.u16(s.id);
  o.str(s.name);
  o.str(s.encoding);
  o.str(s.data);
  return o;
}

Out channel_content(const Channel& c) {
  Out o;
  o.u16(c.id);
  o.u16(c.schema_id);
  o.str(c.topic);
  o.str(c.message_encoding);
  o.string_map(c.metadata);
  return o;
}

const std::array<std::uint32_t, 256>& crc_table() {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}

}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc) {
  const auto& t = crc_table();
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = t[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

// ---- writer ------------------------------------------------------------------------------

McapWriter::McapWriter(const std::string& path, WriterOptions options) : path_(path), opt_(std::move(options)) {
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) throw std::runtime_error(path + ": cannot create the recording");
  open_ = true;
  Out magic;
  magic.raw(kMcapMagic, 8);
  put(magic.b);
  Out h;
  h.str(opt_.profile);
  h.str(opt_.library);
  put(record(kHeader, h));
  out_.flush();
}

McapWriter::~McapWriter() {
  if (open_) {
    try {
      close();
    } catch (...) {
    }
  }
}

void McapWriter::put(const std::vector<std::uint8_t>& bytes) {
  out_.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw std::runtime_error(path_ + ": write failed at byte " + std::to_string(offset_) + " (disk full?)");
  data_crc_ = crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  schemas_.push_back(s);
  put(record(kSchema, schema_content(s)));
  ++stats_.schema_count;
  return s.id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic,
                                      const std::string& message_encoding,
                                      const std::map<std::string, std::string>& metadata) {
  if (schema_id == 0 || schema_id > schemas_.size())
    throw std::invalid_argument("McapWriter::add_channel: unknown schema id " + std::to_string(schema_id));
  Channel c{static_cast<std::uint16_t>(channels_.size() + 1), schema_id, topic, message_encoding, metadata};
  channels_.push_back(c);
  put(record(kChannel, channel_content(c)));
  ++stats_.channel_count;
  return c.id;
}

void McapWriter::write(const Message& m) {
  if (m.channel_id == 0 || m.channel_id > channels_.size())
    throw std::invalid_argument("McapWriter::write: unknown channel id " + std::to_string(m.channel_id));
  if (chunk_.empty()) {
    chunk_start_ = m.log_time;
    chunk_end_ = m.log_time;
  }
  chunk_start_ = std::min(chunk_start_, m.log_time);
  chunk_end_ = std::max(chunk_end_, m.log_time);
  chunk_index_entries_[m.channel_id].emplace_back(m.log_time, chunk_.size());
  Out c;
  c.u16(m.channel_id);
  c.u32(m.sequence);
  c.u64(m.log_time);
  c.u64(m.publish_time);
  c.raw(m.data.data(), m.data.size());
  const auto r = record(kMessage, c);
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  if (stats_.message_count == 0 || m.log_time < stats_.message_start_time) stats_.message_start_time = m.log_time;
  stats_.message_end_time = std::max(stats_.message_end_time, m.log_time);
  ++stats_.message_count;
  ++stats_.channel_message_counts[m.channel_id];
  if (chunk_.size() >= opt_.chunk_size || chunk_end_ - chunk_start_ >= opt_.chunk_duration_ns) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  std::vector<std::uint8_t> compressed;
  std::string compression;
  if (opt_.compress) {
    compressed.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n =
        ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), opt_.zstd_level);
    if (ZSTD_isError(n)) throw std::runtime_error(path_ + ": zstd: " + ZSTD_getErrorName(n));
    compressed.resize(n);
    compression = "zstd";
  } else {
    compressed = chunk_;
  }
  ChunkIndex ix;
  ix.message_start_time = chunk_start_;
  ix.message_end_time = chunk_end_;
  ix.chunk_start_offset = offset_;
  ix.compression = compression;
  ix.compressed_size = compressed.size();
  ix.uncompressed_size = chunk_.size();
  Out c;
  c.u64(chunk_start_);
  c.u64(chunk_end_);
  c.u64(chunk_.size());
  c.u32(crc32(chunk_.data(), chunk_.size()));
  c.str(compression);
  c.u64(compressed.size());
  c.raw(compressed.data(), compressed.size());
  const auto rec = record(kChunk, c);
  put(rec);
  ix.chunk_length = rec.size();
  const std::uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_entries_) {
    Out mi;
    mi.u16(channel);
    mi.u32(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      mi.u64(t);
      mi.u64(off);
    }
    ix.message_index_offsets[channel] = offset_;
    put(record(kMessageIndex, mi));
  }
  ix.message_index_length = offset_ - index_start;
  chunk_indexes_.push_back(ix);
  ++stats_.chunk_count;
  uncompressed_total_ += chunk_.size();
  chunk_.clear();
  chunk_index_entries_.clear();
  out_.flush();  // a killed recorder keeps every completed chunk
}

void McapWriter::close() {
  if (!open_) return;
  flush_chunk();
  Out de;
  de.u32(data_crc_);
  put(record(kDataEnd, de));
  // summary: groups of records, then the summary offsets pointing at each group
  const std::uint64_t summary_start = offset_;
  std::uint32_t summary_crc = 0;
  struct Group {
    std::uint8_t op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto emit = [&](std::uint8_t op, const std::vector<Out>& contents) {
    if (contents.empty()) return;
    Group g{op, offset_, 0};
    for (const auto& c : contents) {
      const auto r = record(op, c);
      summary_crc = crc32(r.data(), r.size(), summary_crc);
      put(r);
    }
    g.length = offset_ - g.start;
    groups.push_back(g);
  };
  std::vector<Out> v;
  for (const auto& s : schemas_) v.push_back(schema_content(s));
  emit(kSchema, v);
  v.clear();
  for (const auto& c : channels_) v.push_back(channel_content(c));
  emit(kChannel, v);
  Out st;
  st.u64(stats_.message_count);
  st.u16(stats_.schema_count);
  st.u32(stats_.channel_count);
  st.u32(stats_.attachment_count);
  st.u32(stats_.metadata_count);
  st.u32(stats_.chunk_count);
  st.u64(stats_.message_start_time);
  st.u64(stats_.message_end_time);
  st.count_map(stats_.channel_message_counts);
  emit(kStatistics, {st});
  v.clear();
  for (const auto& ix : chunk_indexes_) {
    Out c;
    c.u64(ix.message_start_time);
    c.u64(ix.message_end_time);
    c.u64(ix.chunk_start_offset);
    c.u64(ix.chunk_length);
    c.count_map(ix.message_index_offsets);
    c.u64(ix.message_index_length);
    c.str(ix.compression);
    c.u64(ix.compressed_size);
    c.u64(ix.uncompressed_size);
    v.push_back(c);
  }
  emit(kChunkIndex, v);
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) {
    Out so;
    so.u8(g.op);
    so.u64(g.start);
    so.u64(g.length);
    const auto r = record(kSummaryOffset, so);
    summary_crc = crc32(r.data(), r.size(), summary_crc);
    put(r);
  }
  // footer: its CRC covers the summary and the footer up to (not including) the CRC itself
  Out f;
  f.u8(kFooter);
  f.u64(20);
  f.u64(summary_start);
  f.u64(summary_offset_start);
  summary_crc = crc32(f.b.data(), f.b.size(), summary_crc);
  f.u32(summary_crc);
  f.raw(kMcapMagic, 8);
  put(f.b);
  out_.close();
  open_ = false;
}

}  // namespace manyeyes::storage
