#include "manyeyes/assembly/stepped_replay.hpp"

#include "SupervisorStatusPubSubTypes.h"

#include <functional>
#include <map>
#include <memory>

#include "CameraInfoPubSubTypes.h"
#include "JointStatePubSubTypes.h"
#include "ObjectDetectionsPubSubTypes.h"
#include "TrackedObjectPubSubTypes.h"
#include "commander_system.hpp"
#include "manyeyes/assembly/cell.hpp"
#include "manyeyes/dds/conversions.hpp"
#include "manyeyes/dds/raw_type.hpp"
#include "manyeyes/storage/mcap.hpp"
#include "manyeyes/systems/discrete_event_executor.hpp"
#include "occupancy_systems.hpp"

namespace manyeyes {

nlohmann::json SteppedResult::to_json() const {
  nlohmann::json j;
  j["frame_sets"] = frame_sets;
  j["start_ns"] = start;
  j["alters"] = alters;
  j["detections_not_delivered"] = detections_not_delivered;
  j["alarms"] = alarms;
  for (const auto& d : detections) {
    nlohmann::json r = nlohmann::json::array();
    for (const auto& g : d.regions)
      r.push_back({{"centroid_m", {g.centroid.x(), g.centroid.y(), g.centroid.z()}}, {"voxels", g.voxels}});
    j["detections"].push_back({{"frame_index", d.frame_index}, {"capture_ns", d.capture}, {"regions", r}});
  }
  for (const auto& t : tracks)
    j["tracks"].push_back({{"stamp_ns", t.stamp},
                           {"position_m", {t.state[0], t.state[1], t.state[2]}},
                           {"velocity_m_s", {t.state[3], t.state[4], t.state[5]}}});
  for (const auto& [t, p] : phases) j["phases"].push_back({{"stamp_ns", t}, {"phase", to_string(p)}});
  j["lunge_target_m"] = lunge_target ? nlohmann::json({lunge_target->x(), lunge_target->y(), lunge_target->z()})
                                     : nlohmann::json(nullptr);
  j["final_commanded_m"] = {final_commanded.x(), final_commanded.y(), final_commanded.z()};
  j["last_step_ns"] = last_step;
  return j;
}

namespace {

template <class PubSub>
typename PubSub::type decode(const std::string& file, const storage::Message& m, const storage::Channel& ch) {
  typename PubSub::type out;
  if (!dds::decode_payload<PubSub>(m.data, out))
    throw storage::McapError(file, 0, ch.topic + ": a sample does not decode as " + PubSub().getName());
  return out;
}

// When the live run's readers got its detections (by frame index) and estimates (by stamp).
struct LiveDeliveries {
  std::map<std::uint64_t, TimeNs> detections;  // frame index -> when the recorder got them
  std::map<TimeNs, TimeNs> tracker_received;   // capture -> when the live tracker got that set (its estimates say)
  std::map<TimeNs, TimeNs> tracker_fused_by;   // capture -> the first live estimate with a measurement that new
  std::map<TimeNs, TimeNs> tracks;
  std::vector<std::pair<TimeNs, unsigned>> cameras_used;  // per live set in order: capture, cameras fused
  bool has_detections = false, has_tracks = false;
};

// When the live tracker had a set's detections: its own reception stamp when an estimate names
// the set as its newest measurement; else (fused beside a newer one) before the first estimate
// that fused something as new, when that came before the recorder got them (a tick that ran
// late takes what arrived after its scheduled time); else when the recorder got them.
TimeNs live_tracker_reception(const LiveDeliveries& live, TimeNs capture, TimeNs recorded) {
  if (const auto it = live.tracker_received.find(capture); it != live.tracker_received.end()) return it->second;
  if (const auto it = live.tracker_fused_by.lower_bound(capture); it != live.tracker_fused_by.end())
    return std::min(recorded, it->second - 1);
  return recorded;
}

LiveDeliveries live_deliveries(const std::string& mcap) {
  LiveDeliveries live;
  storage::McapReader(mcap).read([&](const storage::Message& m, const storage::Channel& ch, const storage::Schema* s) {
    const std::string type = s ? s->name : "";
    if (type == "ObjectDetections") {
      live.has_detections = true;
      const ObjectDetections d = decode<ObjectDetectionsPubSubType>(mcap, m, ch);
      live.detections[d.frame_index()] = static_cast<TimeNs>(m.log_time);
      live.cameras_used.emplace_back(static_cast<TimeNs>(d.capture_ns()), d.cameras_used());
    } else if (type == "TrackedObject") {
      live.has_tracks = true;
      const TrackedObject t = decode<TrackedObjectPubSubType>(mcap, m, ch);
      live.tracks[static_cast<TimeNs>(t.stamp_ns())] = static_cast<TimeNs>(m.log_time);
      if (t.capture_ns() != 0) {
        live.tracker_received.emplace(static_cast<TimeNs>(t.capture_ns()), static_cast<TimeNs>(t.received_ns()));
        live.tracker_fused_by.emplace(static_cast<TimeNs>(t.capture_ns()), static_cast<TimeNs>(t.stamp_ns()));
      }
    }
  });
  return live;
}

}  // namespace

SteppedResult replay_stepped(const std::string& mcap, const CellConfig& cell, const dds::ContractSet& contracts,
                             const std::string& backgrounds) {
  SteppedResult out;
  const LiveDeliveries live = live_deliveries(mcap);
  dds::RunContext run;
  run.cell = cell;
  run.collage_dir = backgrounds;
  std::vector<std::unique_ptr<systems::System>> pipeline;
  CommanderSystem* commander = nullptr;
  std::unique_ptr<systems::DiscreteEventExecutor> ex;
  auto build = [&](TimeNs start) {
    ex = std::make_unique<systems::DiscreteEventExecutor>(start);
    for (const char* name : {"occupancy", "tracker", "commander"})
      for (auto& s : make_systems(name, contracts, run, start)) pipeline.push_back(std::move(s));
    for (auto& s : pipeline) {
      ex->add(*s);
      if (auto* c = dynamic_cast<CommanderSystem*>(s.get())) commander = c;
    }
    ex->set_transport(
        [&, tables = 0u](const std::string& topic, const void* msg, TimeNs published) mutable -> std::optional<TimeNs> {
          // The live table builder took its time over each camera's table, in the order the camera
          // infos came: the n-th camera joined the live fusion at the first set it fused n cameras.
          if (topic == ports::kCameraTable.topic() && live.has_detections) {
            ++tables;
            for (const auto& [capture, used] : live.cameras_used)
              if (used >= tables) return std::max(capture, published);
            return std::nullopt;  // never in the live fusion
          }
          if (topic == ports::kObjectDetections.topic() && live.has_detections) {
            const auto& d = *static_cast<const ObjectDetections*>(msg);
            const auto it = live.detections.find(d.frame_index());
            if (it == live.detections.end()) return std::nullopt;
            return std::max(live_tracker_reception(live, static_cast<TimeNs>(d.capture_ns()), it->second), published);
          }
          if (topic == ports::kTrackedObject.topic() && live.has_tracks) {
            const auto it = live.tracks.find(static_cast<TimeNs>(static_cast<const TrackedObject*>(msg)->stamp_ns()));
            if (it != live.tracks.end()) return std::max(it->second, published);
          }
          return published;
        });
    ex->tap(ports::kObjectDetections.topic(), [&](const void* msg, TimeNs) {
      const auto& d = *static_cast<const ObjectDetections*>(msg);
      out.detections.push_back(
          {d.frame_index(), static_cast<TimeNs>(d.capture_ns()), dds::to_detection_set(d, 0).regions});
    });
    ex->tap(ports::kTrackedObject.topic(), [&](const void* msg, TimeNs) {
      const auto& t = *static_cast<const TrackedObject*>(msg);
      if (t.valid()) out.tracks.push_back(dds::to_track_estimate(t));
    });
    ex->tap(ports::kAlterCommand.topic(), [&](const void* msg, TimeNs published) {
      const auto& a = *static_cast<const AlterCommand*>(msg);
      ++out.alters;
      if (a.dx_m() != 0 || a.dy_m() != 0 || a.dz_m() != 0) out.last_step = published;
    });
  };

  // A recorder's listener threads write in arrival order, which can differ from log-time order
  // by a little: messages are held for kReorderWindow and fed to the executor in time order.
  constexpr TimeNs kReorderWindow = 500 * kNsPerMs;
  std::multimap<TimeNs, std::function<void()>> held;
  TimeNs last = 0, fed = 0;
  auto feed_until = [&](TimeNs until) {
    while (!held.empty() && held.begin()->first <= until) {
      const TimeNs t = held.begin()->first;
      // messages at t reach their readers before the periodic events at t (as in the executor)
      ex->run_until(t - 1);
      held.begin()->second();
      held.erase(held.begin());
      fed = t;
    }
  };
  storage::McapReader(mcap).read([&](const storage::Message& m, const storage::Channel& ch, const storage::Schema* s) {
    const TimeNs t = static_cast<TimeNs>(m.log_time);
    const TimeNs source = static_cast<TimeNs>(m.publish_time);
    if (!ex) {
      build(t - kReorderWindow);
      out.start = t;
    }
    if (t < fed)
      throw storage::McapError(mcap, 0,
                               ch.topic + ": a message logged at " + std::to_string(t) +
                                   " ns comes after one logged at " + std::to_string(fed) +
                                   " ns, more than the replay's reorder window (" +
                                   std::to_string(ns_to_ms(kReorderWindow)) + " ms) out of order");
    out.start = std::min(out.start, t);
    last = std::max(last, t);
    const std::string type = s ? s->name : "";
    if (type == "CameraInfo") {
      const CameraInfo ci = decode<CameraInfoPubSubType>(mcap, m, ch);
      held.emplace(
          t, [&, ci, source, t] { ex->inject(ports::kCameraInfo, static_cast<int>(ci.camera_id()), ci, source, t); });
    } else if (type == "CameraFrame") {
      std::shared_ptr<PlainCameraFrame> f(new PlainCameraFrame);  // not on the stack: 1.3 MB
      if (!dds::decode_payload<PlainCameraFramePubSubType>(m.data, *f))
        throw storage::McapError(mcap, 0, ch.topic + ": a sample does not decode as CameraFrame");
      held.emplace(
          t, [&, f, source, t] { ex->inject(ports::kCameraFrame, static_cast<int>(f->camera_id()), *f, source, t); });
    } else if (type == "JointState") {
      const JointState js = decode<JointStatePubSubType>(mcap, m, ch);
      held.emplace(t, [&, js, source, t] { ex->inject(ports::kJointState, 0, js, source, t); });
    } else if (type == "SupervisorStatus") {  // the live robot's: whether the commander may move it
      const SupervisorStatus st = decode<SupervisorStatusPubSubType>(mcap, m, ch);
      held.emplace(t, [&, st, source, t] { ex->inject(ports::kSupervisorStatus, 0, st, source, t); });
    }
    feed_until(last - kReorderWindow);
  });
  if (ex) feed_until(last);
  if (!ex) return out;
  ex->run_until(last);  // up to the recording's end, where the live run's last deliveries are
  if (const auto it = ex->lost().find(ports::kObjectDetections.topic()); it != ex->lost().end())
    out.detections_not_delivered = it->second;
  out.frame_sets = static_cast<long>(out.detections.size());
  for (const auto& a : ex->alarm_log()) ++out.alarms[a.kind];
  const CommanderReport c = commander->typed_report();
  out.phases = c.phase_changes;
  out.final_commanded = c.commanded;
  // the lunge's end: where the committed plan left the bowl once its last steps ran out
  if (c.phase == CommandPhase::kHolding) out.lunge_target = c.commanded;
  return out;
}

}  // namespace manyeyes
