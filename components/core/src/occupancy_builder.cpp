#include "manyeyes/occupancy_builder.hpp"

#include "manyeyes/silhouette.hpp"

#include <algorithm>
#include <stdexcept>

namespace manyeyes {

OccupancyBuilder::OccupancyBuilder(const OccupancyConfig& config, std::optional<OccupancyConfig> field)
    : config_(config),
      grid_(config),
      field_(field ? std::optional<OccupancyGrid>(OccupancyGrid(*field)) : std::nullopt),
      pool_(config.threads > 1 ? std::make_unique<WorkerPool>(config.threads) : nullptr) {}

OccupancyBuilder::~OccupancyBuilder() = default;

int OccupancyBuilder::threads() const { return pool_ ? pool_->threads() : 1; }

void OccupancyBuilder::set_camera(std::size_t slot, const CameraModel& model) {
  install_camera(slot, model, grid_.build_table(model), build_field_table(model));
}

void OccupancyBuilder::install_camera(std::size_t slot, const CameraModel& model, CameraTable table,
                                      CameraTable field_table) {
  if (slot >= models_.size()) models_.resize(slot + 1);
  models_[slot] = model;
  grid_.install(slot, std::move(table));
  if (field_) {
    if (field_table.empty()) field_table = field_->build_table(model);
    field_->install(slot, std::move(field_table));
  }
}

void OccupancyBuilder::remove_camera(std::size_t slot) {
  grid_.remove_camera(slot);
  if (field_) field_->remove_camera(slot);
}

void OccupancyBuilder::set_background(std::size_t slot, cv::Mat background, cv::Mat revealed) {
  if (slot >= backgrounds_.size()) {
    backgrounds_.resize(slot + 1);
    unrevealed_.resize(slot + 1);
  }
  if (!revealed.empty() && revealed.size() != background.size())
    throw std::invalid_argument("OccupancyBuilder: revealed mask and background sizes differ");
  unrevealed_[slot] = revealed.empty() || cv::countNonZero(revealed) == static_cast<int>(revealed.total())
                          ? cv::Mat()
                          : cv::Mat(revealed == 0);
  backgrounds_[slot] = std::move(background);
}

std::vector<std::size_t> OccupancyBuilder::process(const std::vector<const cv::Mat*>& frames,
                                                   const LinkCylinders* robot, CarveResult& out) {
  std::vector<std::size_t> mismatched;
  // the set's buffers are the builder's: once warm a frame set allocates nothing
  if (masks_.size() < frames.size()) masks_.resize(frames.size());
  used_.assign(frames.size(), nullptr);
  std::vector<std::size_t>& todo = todo_;
  todo.clear();
  for (std::size_t s = 0; s < frames.size(); ++s) {
    if (!frames[s] || !has_camera(s) || !has_background(s)) continue;
    // a frame must match both its background and the calibration its voxel table was built for
    const auto& k = models_[s].intrinsics();
    if (backgrounds_[s].size() != frames[s]->size() || frames[s]->cols != k.width || frames[s]->rows != k.height) {
      mismatched.push_back(s);
      continue;
    }
    todo.push_back(s);
  }
  // one difference per pixel, per camera (in parallel when the builder has threads)
  auto difference = [&](std::size_t k) {
    const std::size_t s = todo[k];
    // where the collage never saw the background there is nothing to compare with: unknown
    difference_mask(*frames[s], backgrounds_[s], config_.diff_threshold, masks_[s],
                    unrevealed_[s].empty() ? nullptr : &unrevealed_[s]);
    // where the robot may be seen this camera abstains (see OccupancyGrid)
    if (robot) mark_robot(models_[s], *robot, config_.robot_mask_margin_m, kMaskUnknown, masks_[s]);
  };
  if (pool_)
    pool_->run(todo.size(), difference);
  else
    for (std::size_t k = 0; k < todo.size(); ++k) difference(k);
  for (const auto s : todo) used_[s] = &masks_[s];
  grid_.carve(used_, robot, out, pool_.get());
  return mismatched;
}

const std::vector<std::size_t>& OccupancyBuilder::carve_field(const LinkCylinders* robot, CarveResult& out) {
  if (!field_) throw std::logic_error("OccupancyBuilder::carve_field: the builder has no protective field");
  field_masks_ = used_;  // kept between sets: nothing allocated once warm
  field_masks_.resize(std::max(field_masks_.size(), models_.size()), nullptr);
  if (unseen_.size() < models_.size()) unseen_.resize(models_.size());  // before any pointer into it
  field_unseen_.clear();
  for (std::size_t s = 0; s < models_.size(); ++s) {
    if (!field_->has_camera(s) || (s < used_.size() && used_[s])) continue;
    const auto& k = models_[s].intrinsics();
    if (unseen_[s].cols != k.width || unseen_[s].rows != k.height)
      unseen_[s] = cv::Mat(k.height, k.width, CV_8UC1, cv::Scalar(kMaskOccupied));
    field_masks_[s] = &unseen_[s];
    field_unseen_.push_back(s);
  }
  field_->carve(field_masks_, robot, out, pool_.get());
  return field_unseen_;
}

}  // namespace manyeyes
