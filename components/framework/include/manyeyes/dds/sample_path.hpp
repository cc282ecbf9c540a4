#pragma once
// How a sample travels from a writer to a reader in Fast DDS 2.9.1, and the copies of its
// payload that path makes (read off the 2.9.1 source; docs/performance.md, "copies per frame"):
//  - intraprocess: both in one process, intraprocess delivery on (the library default). The
//    reader's pool copies the writer's payload (TopicPayloadPool::get_payload): 1 copy. It takes
//    precedence over data-sharing (ReaderLocator::start: is_datasharing &= !is_local_reader_).
//  - data-sharing: another process on this host, both endpoints with data-sharing on. The reader
//    reads the writer's shared segment in place (DataSharing ReaderPool): 0 copies.
//  - network: the shared-memory transport or UDP: into the transport's buffer and out of it into
//    the reader's pool: 2 copies (UDP adds the kernel's).
// Pure: the facts come from the GUIDs and the discovered QoS (dds::Node).
#include <array>
#include <cstdint>

namespace manyeyes::dds {

enum class SamplePath { kIntraprocess = 0, kDataSharing = 1, kNetwork = 2 };
inline constexpr std::array<SamplePath, 3> kSamplePaths{SamplePath::kIntraprocess, SamplePath::kDataSharing,
                                                        SamplePath::kNetwork};

struct PathFacts {
  bool same_process = false;
  bool same_host = false;
  bool intraprocess_delivery = true;  // the library setting (XML library_settings)
  bool writer_shares = false;         // the writer's data-sharing is not OFF
  bool reader_shares = false;         // the reader's data-sharing is not OFF
};

constexpr SamplePath sample_path(const PathFacts& f) {
  if (f.same_process && f.intraprocess_delivery) return SamplePath::kIntraprocess;
  if (f.same_host && f.writer_shares && f.reader_shares) return SamplePath::kDataSharing;
  return SamplePath::kNetwork;
}

// Copies of the payload between the writer's history and the reader's sample.
constexpr int path_copies(SamplePath p) {
  return p == SamplePath::kDataSharing ? 0 : p == SamplePath::kIntraprocess ? 1 : 2;
}

constexpr const char* path_name(SamplePath p) {
  return p == SamplePath::kDataSharing ? "data_sharing" : p == SamplePath::kIntraprocess ? "intraprocess" : "network";
}

}  // namespace manyeyes::dds
