#pragma once
// One frame set in, occupancy out: difference every frame against its camera's background,
// mark where the robot may be seen as unknown, carve the visual hull, remove the robot, find
// the regions. Pure computation: the occupancy component runs it on live frames, a stepped
// replay on recorded ones.
#include <vector>

#include <opencv2/core.hpp>

#include <memory>
#include <optional>

#include "manyeyes/occupancy_grid.hpp"
#include "manyeyes/worker_pool.hpp"

namespace manyeyes {

class OccupancyBuilder {
 public:
  // `field`: a second, coarser grid carved from the same masks (the protective field,
  // CellConfig::field_grid); none when not given.
  explicit OccupancyBuilder(const OccupancyConfig& config, std::optional<OccupancyConfig> field = std::nullopt);
  ~OccupancyBuilder();

  // Once per calibration: the camera's model and its voxel -> pixel look-up table.
  void set_camera(std::size_t slot, const CameraModel& model);
  // The same in two steps, so a live builder builds the table on another thread (const,
  // thread-safe) and only the cheap install waits for the frame-set work.
  CameraTable build_table(const CameraModel& model) const { return grid_.build_table(model); }
  // the field's table (empty without a field)
  CameraTable build_field_table(const CameraModel& model) const {
    return field_ ? field_->build_table(model) : CameraTable{};
  }
  void install_camera(std::size_t slot, const CameraModel& model, CameraTable table, CameraTable field_table = {});
  void remove_camera(std::size_t slot);
  // The collage's background and where it was revealed (255); unrevealed pixels abstain.
  // An empty `revealed` means every pixel is known.
  void set_background(std::size_t slot, cv::Mat background, cv::Mat revealed = {});
  bool has_camera(std::size_t slot) const { return slot < models_.size() && grid_.has_camera(slot); }
  bool has_background(std::size_t slot) const { return slot < backgrounds_.size() && !backgrounds_[slot].empty(); }

  // frames[slot]: that camera's frame of this set (nullptr: absent). Slots without a camera
  // model or background abstain; slots whose frame size differs from their background are
  // skipped and returned.
  std::vector<std::size_t> process(const std::vector<const cv::Mat*>& frames, const LinkCylinders* robot,
                                   CarveResult& out);
  // The field's carve of the last process()'s masks (after the detections are out: the field
  // never delays them). Throws std::logic_error without a field.
  //
  // Unseen is occupied: a camera with a field table whose frame did not carve this set (absent,
  // no background, the wrong size) votes foreground over its whole image, so a voxel is free
  // only where a camera that did carve saw background through it, and space that only the
  // missing cameras could have cleared stays in the field as a region. Returns those cameras'
  // slots (empty when every camera with a table carved).
  const std::vector<std::size_t>& carve_field(const LinkCylinders* robot, CarveResult& out);

  const OccupancyGrid& grid() const { return grid_; }
  // the last process()'s masks, by slot (nullptr: the camera abstained)
  const std::vector<const cv::Mat*>& last_masks() const { return used_; }
  const OccupancyGrid* field() const { return field_ ? &*field_ : nullptr; }
  int threads() const;
  WorkerPool* pool() const { return pool_.get(); }  // none with one thread

 private:
  OccupancyConfig config_;
  OccupancyGrid grid_;
  std::optional<OccupancyGrid> field_;
  std::vector<CameraModel> models_;
  std::vector<cv::Mat> backgrounds_;
  std::vector<cv::Mat> unrevealed_;   // 255 where the collage never saw the background
  std::vector<cv::Mat> masks_;        // reused between frame sets
  std::vector<const cv::Mat*> used_;  // the last set's masks (nullptr: abstained)
  std::vector<std::size_t> todo_;     // the slots a set differences
  std::vector<cv::Mat> unseen_;       // per slot: all foreground, for a camera that did not carve
  std::vector<const cv::Mat*> field_masks_;
  std::vector<std::size_t> field_unseen_;
  std::unique_ptr<WorkerPool> pool_;  // occupancy.threads > 1
};

}  // namespace manyeyes
