#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <set>

#include "manyeyes/storage/mcap.hpp"

namespace manyeyes::storage {
namespace {

// Bounds-checked little-endian parsing; errors name the file and absolute offset.
struct In {
  const std::uint8_t* p;
  std::size_t n, pos = 0;
  const std::string& file;
  std::uint64_t base;
  std::string where;  // "" or "in the chunk at byte N, uncompressed offset"
  In(const std::uint8_t* data, std::size_t size, const std::string& f, std::uint64_t offset, std::string w = "")
      : p(data), n(size), file(f), base(offset), where(std::move(w)) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw McapError(file, base + (where.empty() ? pos : 0),
                    where.empty() ? what : what + " (" + where + " " + std::to_string(pos) + ")");
  }
  void need(std::size_t k, const char* what) const {
    if (n - pos < k) fail(std::string("record too short for its ") + what);
  }
  template <class T>
  T le(const char* what) {
    need(sizeof(T), what);
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<std::uint64_t>(p[pos + i]) << (8 * i);
    pos += sizeof(T);
    return static_cast<T>(v);
  }
  std::uint16_t u16(const char* w) { return le<std::uint16_t>(w); }
  std::uint32_t u32(const char* w) { return le<std::uint32_t>(w); }
  std::uint64_t u64(const char* w) { return le<std::uint64_t>(w); }
  std::uint8_t u8(const char* w) { return le<std::uint8_t>(w); }
  std::string str(const char* w) {
    const std::uint32_t len = u32(w);
    need(len, w);
    std::string s(reinterpret_cast<const char*>(p + pos), len);
    pos += len;
    return s;
  }
  std::map<std::string, std::string> string_map(const char* w) {
    const std::uint32_t len = u32(w);
    need(len, w);
    const std::size_t end = pos + len;
    std::map<std::string, std::string> m;
    while (pos < end) {
      std::string k = str(w);
      m[k] = str(w);
    }
    if (pos != end) fail(std::string("malformed map in ") + w);
    return m;
  }
  std::map<std::uint16_t, std::uint64_t> count_map(const char* w) {
    const std::uint32_t len = u32(w);
    if (len % 10) fail(std::string("malformed map in ") + w);
    need(len, w);
    std::map<std::uint16_t, std::uint64_t> m;
    for (std::uint32_t i = 0; i < len / 10; ++i) {
      const std::uint16_t k = u16(w);
      m[k] = u64(w);
    }
    return m;
  }
};

std::string hex(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", v);
  return b;
}

}  // namespace

McapReader::McapReader(std::string path) : path_(std::move(path)) {}

namespace {

// One pass over a file: the reader's state and a method per record kind.
struct ReadPass {
  ReadPass(const std::string& file, const std::function<void(const Message&, const Channel&, const Schema*)>& cb)
      : path_(file), on_message(cb) {}

  const std::string& path_;
  const std::function<void(const Message&, const Channel&, const Schema*)>& on_message;
  std::ifstream f;
  std::uint64_t size = 0;
  ReadResult out;
  std::uint32_t data_crc = 0, summary_crc = 0;
  std::uint64_t offset = 8, summary_start = 0;
  bool header = false, data_end = false, footer = false;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::map<std::uint64_t, std::uint64_t> chunk_lengths;        // chunk offset -> record length
  std::map<std::uint8_t, std::set<std::uint64_t>> summary_at;  // opcode -> record offsets in the summary
  std::uint64_t messages = 0;
  std::map<std::uint16_t, std::uint64_t> per_channel;
  struct Indexed {
    std::uint16_t channel;
    std::uint64_t log_time;
  };
  std::map<std::uint64_t, Indexed> last_chunk;  // uncompressed offset -> message
  std::uint64_t last_chunk_offset = 0;
  std::vector<std::uint8_t> buf, plain;
  std::uint8_t head[9];

  void open() {
    f.open(path_, std::ios::binary);
    if (!f) throw McapError(path_, 0, "cannot open the file");
    f.seekg(0, std::ios::end);
    size = static_cast<std::uint64_t>(f.tellg());
    f.seekg(0);
    out.file_bytes = size;
    std::uint8_t magic[8];
    if (size < 8 || !f.read(reinterpret_cast<char*>(magic), 8) || std::memcmp(magic, kMcapMagic, 8) != 0)
      throw McapError(path_, 0, "not an MCAP file: it does not begin with the MCAP magic bytes");
    data_crc = crc32(magic, 8);
  }

  Message deliver(In& in, std::uint64_t len) {
    Message m;
    m.channel_id = in.u16("message channel id");
    m.sequence = in.u32("message sequence");
    m.log_time = in.u64("message log time");
    m.publish_time = in.u64("message publish time");
    m.data.assign(in.p + in.pos, in.p + len);
    const auto ch = channels.find(m.channel_id);
    if (ch == channels.end())
      in.fail("message on channel " + std::to_string(m.channel_id) + ", which no Channel record defines");
    const auto sc = schemas.find(ch->second.schema_id);
    ++messages;
    ++per_channel[m.channel_id];
    if (on_message) on_message(m, ch->second, sc == schemas.end() ? nullptr : &sc->second);
    return m;
  }

  void define_schema(In& in) {
    Schema s;
    s.id = in.u16("schema id");
    s.name = in.str("schema name");
    s.encoding = in.str("schema encoding");
    s.data = in.str("schema data");
    if (s.id == 0) in.fail("schema id 0 is reserved");
    const auto it = schemas.find(s.id);
    if (it != schemas.end() && (it->second.name != s.name || it->second.data != s.data))
      in.fail("schema " + std::to_string(s.id) + " is defined twice with different contents");
    schemas[s.id] = s;
  }

  void define_channel(In& in) {
    Channel c;
    c.id = in.u16("channel id");
    c.schema_id = in.u16("channel schema id");
    c.topic = in.str("channel topic");
    c.message_encoding = in.str("channel message encoding");
    c.metadata = in.string_map("channel metadata");
    if (c.schema_id != 0 && !schemas.count(c.schema_id))
      in.fail("channel " + std::to_string(c.id) + " (" + c.topic + ") refers to unknown schema " +
              std::to_string(c.schema_id));
    const auto it = channels.find(c.id);
    if (it != channels.end() && (it->second.topic != c.topic || it->second.schema_id != c.schema_id))
      in.fail("channel " + std::to_string(c.id) + " is defined twice with different contents");
    channels[c.id] = c;
  }

  // The next record's header and body into `buf`; false where a tolerated truncation ends the data.
  bool next(bool strict, std::uint8_t& op, std::uint64_t& len) {
    if (size - offset < 9) {
      if (strict || data_end)
        throw McapError(path_, offset,
                        "truncated: " + std::to_string(size - offset) + " bytes left where a record header needs 9");
      return false;
    }
    f.read(reinterpret_cast<char*>(head), 9);
    op = head[0];
    len = 0;
    for (int i = 0; i < 8; ++i) len |= static_cast<std::uint64_t>(head[1 + i]) << (8 * i);
    if (len > size - offset - 9) {
      if (strict || data_end)
        throw McapError(path_, offset,
                        "truncated: a record (opcode " + std::to_string(op) + ") of " + std::to_string(len) +
                            " bytes runs past the end of the file (" + std::to_string(size) + " bytes)");
      return false;
    }
    buf.resize(len);
    if (len && !f.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(len)))
      throw McapError(path_, offset, "read error");
    if (!header && op != 0x01) throw McapError(path_, offset, "the first record is not a Header");
    if (!data_end && op != 0x0F) {
      data_crc = crc32(head, 9, data_crc);
      data_crc = crc32(buf.data(), len, data_crc);
    }
    if (data_end && op != 0x02) {
      summary_crc = crc32(head, 9, summary_crc);
      summary_crc = crc32(buf.data(), len, summary_crc);
      summary_at[op].insert(offset);
    }
    return true;
  }

  void chunk(In& in, std::uint64_t len) {
    if (data_end) throw McapError(path_, offset, "a Chunk record in the summary section");
    in.u64("chunk start time");
    in.u64("chunk end time");
    const std::uint64_t usize = in.u64("chunk uncompressed size");
    const std::uint32_t ucrc = in.u32("chunk uncompressed crc");
    const std::string compression = in.str("chunk compression");
    const std::uint64_t clen = in.u64("chunk records length");
    if (clen != len - in.pos) in.fail("chunk records length " + std::to_string(clen) + " does not match the record");
    const std::uint8_t* data = buf.data() + in.pos;
    if (usize > (1ull << 32)) in.fail("chunk claims " + std::to_string(usize) + " uncompressed bytes");
    if (compression == "zstd") {
      plain.resize(usize);
      const std::size_t n = ZSTD_decompress(plain.data(), usize, data, clen);
      if (ZSTD_isError(n) || n != usize)
        throw McapError(path_, offset,
                        "chunk does not decompress to its " + std::to_string(usize) + " bytes (zstd: " +
                            (ZSTD_isError(n) ? ZSTD_getErrorName(n) : std::to_string(n) + " bytes") + ")");
    } else if (compression.empty()) {
      if (clen != usize) throw McapError(path_, offset, "uncompressed chunk size mismatch");
      plain.assign(data, data + clen);
    } else {
      throw McapError(path_, offset, "chunk compression '" + compression + "' is not supported (zstd or none)");
    }
    if (ucrc != 0) {
      const std::uint32_t got = crc32(plain.data(), plain.size());
      if (got != ucrc)
        throw McapError(path_, offset,
                        "chunk CRC mismatch: the record says " + hex(ucrc) + ", the data gives " + hex(got));
    }
    last_chunk.clear();
    last_chunk_offset = offset;
    const std::string where = "in the chunk at byte " + std::to_string(offset) + ", uncompressed offset";
    std::size_t pos = 0;
    while (pos < plain.size()) {
      In rec(plain.data() + pos, plain.size() - pos, path_, offset, where);
      const std::uint8_t iop = rec.u8("record opcode");
      const std::uint64_t ilen = rec.u64("record length");
      if (ilen > plain.size() - pos - 9) rec.fail("a record runs past the end of its chunk");
      In body(plain.data() + pos + 9, ilen, path_, offset, where);
      if (iop == 0x03)
        define_schema(body);
      else if (iop == 0x04)
        define_channel(body);
      else if (iop == 0x05) {
        const Message m = deliver(body, ilen);
        last_chunk[pos] = {m.channel_id, m.log_time};
      } else
        rec.fail("record opcode " + std::to_string(iop) + " inside a chunk");
      pos += 9 + ilen;
    }
    chunk_lengths[offset] = 9 + len;
  }

  void message_index(In& in, std::uint64_t len) {
    const std::uint16_t ch = in.u16("message index channel");
    const std::uint32_t blen = in.u32("message index records");
    if (blen % 16 || blen != len - in.pos) in.fail("malformed message index");
    std::size_t count = 0;
    for (std::uint32_t i = 0; i < blen / 16; ++i) {
      const std::uint64_t t = in.u64("index time"), o = in.u64("index offset");
      const auto it = last_chunk.find(o);
      if (it == last_chunk.end() || it->second.channel != ch || it->second.log_time != t)
        in.fail("message index of channel " + std::to_string(ch) + " points at offset " + std::to_string(o) +
                " of the chunk at byte " + std::to_string(last_chunk_offset) + ", where there is no such message");
      ++count;
    }
    const auto n =
        std::count_if(last_chunk.begin(), last_chunk.end(), [&](const auto& e) { return e.second.channel == ch; });
    if (static_cast<std::size_t>(n) != count)
      in.fail("message index of channel " + std::to_string(ch) + " lists " + std::to_string(count) +
              " of the chunk's " + std::to_string(n) + " messages");
  }

  void end_of_data(In& in, std::uint64_t len) {
    const std::uint32_t crc = in.u32("data section crc");
    if (crc != 0 && crc != data_crc)
      throw McapError(path_, offset,
                      "data section CRC mismatch: the file says " + hex(crc) + ", the data gives " + hex(data_crc));
    data_end = true;
    summary_start = offset + 9 + len;
  }

  void statistics(In& in) {
    Statistics& s = out.statistics;
    s.message_count = in.u64("statistics");
    s.schema_count = in.u16("statistics");
    s.channel_count = in.u32("statistics");
    s.attachment_count = in.u32("statistics");
    s.metadata_count = in.u32("statistics");
    s.chunk_count = in.u32("statistics");
    s.message_start_time = in.u64("statistics");
    s.message_end_time = in.u64("statistics");
    s.channel_message_counts = in.count_map("statistics");
    if (s.message_count != messages || s.channel_message_counts != per_channel)
      throw McapError(path_, offset,
                      "statistics say " + std::to_string(s.message_count) + " messages, the file holds " +
                          std::to_string(messages));
    if (s.chunk_count != chunk_lengths.size())
      throw McapError(path_, offset,
                      "statistics say " + std::to_string(s.chunk_count) + " chunks, the file holds " +
                          std::to_string(chunk_lengths.size()));
  }

  void chunk_index(In& in) {
    ChunkIndex ix;
    ix.message_start_time = in.u64("chunk index");
    ix.message_end_time = in.u64("chunk index");
    ix.chunk_start_offset = in.u64("chunk index");
    ix.chunk_length = in.u64("chunk index");
    ix.message_index_offsets = in.count_map("chunk index");
    ix.message_index_length = in.u64("chunk index");
    ix.compression = in.str("chunk index");
    ix.compressed_size = in.u64("chunk index");
    ix.uncompressed_size = in.u64("chunk index");
    const auto it = chunk_lengths.find(ix.chunk_start_offset);
    if (it == chunk_lengths.end() || it->second != ix.chunk_length)
      throw McapError(path_, offset,
                      "chunk index points at byte " + std::to_string(ix.chunk_start_offset) +
                          ", where there is no chunk of " + std::to_string(ix.chunk_length) + " bytes");
    out.chunks.push_back(ix);
  }

  void summary_offset(In& in) {
    const std::uint8_t gop = in.u8("summary offset");
    const std::uint64_t start = in.u64("summary offset"), glen = in.u64("summary offset");
    const auto& at = summary_at[gop];
    if (!at.count(start) || start + glen > offset)
      throw McapError(path_, offset,
                      "summary offset for opcode " + std::to_string(gop) + " points at byte " + std::to_string(start) +
                          ", where that group does not start");
  }

  void end_of_file(In& in, std::uint64_t len) {
    const std::uint64_t ss = in.u64("footer"), sos = in.u64("footer");
    (void)sos;
    summary_crc = crc32(head, 9, summary_crc);
    summary_crc = crc32(buf.data(), 16, summary_crc);
    const std::uint32_t crc = in.u32("footer");
    if (ss != 0 && ss != summary_start)
      throw McapError(path_, offset,
                      "footer says the summary starts at byte " + std::to_string(ss) + ", it starts at " +
                          std::to_string(summary_start));
    if (ss != 0 && crc != 0 && crc != summary_crc)
      throw McapError(path_, offset,
                      "summary CRC mismatch: the footer says " + hex(crc) + ", the summary gives " + hex(summary_crc));
    std::uint8_t tail[8];
    if (size - (offset + 9 + len) != 8 || !f.read(reinterpret_cast<char*>(tail), 8) ||
        std::memcmp(tail, kMcapMagic, 8) != 0)
      throw McapError(path_, offset + 9 + len,
                      "the footer is not followed by the closing magic bytes at the end of the file");
    footer = true;
    out.has_summary = ss != 0;
  }

  // One record of the file's top level; false after the footer.
  bool record(std::uint8_t op, std::uint64_t len) {
    In in(buf.data(), len, path_, offset + 9);
    switch (op) {
      case 0x01:  // Header
        if (header) throw McapError(path_, offset, "a second Header record");
        in.str("header profile");
        in.str("header library");
        header = true;
        break;
      case 0x03:  // Schema
        define_schema(in);
        break;
      case 0x04:  // Channel
        define_channel(in);
        break;
      case 0x05:  // Message outside a chunk
        if (data_end) throw McapError(path_, offset, "a Message record in the summary section");
        deliver(in, len);
        break;
      case 0x06:  // Chunk
        chunk(in, len);
        break;
      case 0x07:  // Message Index: must describe the chunk before it
        message_index(in, len);
        break;
      case 0x0F:  // Data End
        end_of_data(in, len);
        break;
      case 0x0B:
        statistics(in);
        break;
      case 0x08:
        chunk_index(in);
        break;
      case 0x0E:
        summary_offset(in);
        break;
      case 0x02:  // Footer
        end_of_file(in, len);
        offset = size;  // done
        return false;
      default:  // attachments, metadata and their indexes, unknown opcodes: skipped, as the spec allows
        break;
    }
    offset += 9 + len;
    return true;
  }
};

}  // namespace

ReadResult McapReader::read(const std::function<void(const Message&, const Channel&, const Schema*)>& on_message,
                            bool require_summary, bool strict) {
  ReadPass r(path_, on_message);
  r.open();
  std::uint8_t op = 0;
  std::uint64_t len = 0;
  while (r.offset < r.size && r.next(strict, op, len) && r.record(op, len)) {
  }
  auto& out = r.out;
  const auto& footer = r.footer;
  const auto& data_end = r.data_end;
  const auto& offset = r.offset;
  const auto& size = r.size;
  out.readable_bytes = footer ? size : offset;
  if (!footer && require_summary)
    throw McapError(path_, offset,
                    data_end ? "the file ends before its footer"
                             : "no summary or footer: the recording was not closed (was the recorder "
                               "killed?); `manyeyes record --recover` rebuilds it");
  for (const auto& [id, s] : r.schemas) out.schemas.push_back(s);
  for (const auto& [id, c] : r.channels) out.channels.push_back(c);
  out.message_count = r.messages;
  if (!footer) {
    out.statistics.message_count = r.messages;
    out.statistics.channel_message_counts = r.per_channel;
  }
  return out;
}

std::uint64_t McapReader::recover(const std::string& damaged, const std::string& out_path, Statistics* stats) {
  McapWriter w(out_path);
  std::map<std::uint16_t, std::uint16_t> schema_ids, channel_ids;
  McapReader r(damaged);
  const ReadResult res = r.read(
      [&](const Message& m, const Channel& c, const Schema* s) {
        auto ch = channel_ids.find(c.id);
        if (ch == channel_ids.end()) {
          std::uint16_t sid = 0;
          if (s) {
            auto it = schema_ids.find(s->id);
            if (it == schema_ids.end())
              it = schema_ids.emplace(s->id, w.add_schema(s->name, s->encoding, s->data)).first;
            sid = it->second;
          }
          if (sid == 0) throw McapError(damaged, 0, "channel " + c.topic + " has no schema; cannot recover it");
          ch = channel_ids.emplace(c.id, w.add_channel(sid, c.topic, c.message_encoding, c.metadata)).first;
        }
        Message copy = m;
        copy.channel_id = ch->second;
        w.write(copy);
      },
      false, false);
  w.close();
  if (stats) *stats = w.statistics();
  return res.readable_bytes;
}

}  // namespace manyeyes::storage
