// Speed and separation monitoring's pure parts (separation.hpp): S_p's terms, the distances, and
// what the field counts as a part or an intruder.
#include <gtest/gtest.h>

#include <cmath>

#include "manyeyes/separation.hpp"

using namespace manyeyes;

namespace {

SeparationTiming timing() {
  SeparationTiming t;
  t.frame_period = ms_to_ns(100.0 / 3);
  t.field_budget = 30 * kNsPerMs;
  t.dc = 4 * kNsPerMs;
  t.motion_lag_max = 138 * kNsPerMs;
  t.stop_t_acc = 100 * kNsPerMs;
  t.joint_period = 16 * kNsPerMs;
  return t;
}

}  // namespace

TEST(Separation, TheDistanceIsTheSumOfItsIsoTermsFromTheContractChain) {
  const SeparationGeometry g{0.05, 2, 0.004, 1.6};
  const ProtectiveSeparation p = protective_separation(timing(), g, 0.5);
  // T_r = Δs + budget + Δc + Δf_max, T_s = 2 t_acc
  EXPECT_NEAR(p.reaction_ms, 100.0 / 3 + 30 + 4 + 138, 1e-6);
  EXPECT_DOUBLE_EQ(p.stop_ms, 200);
  const double tr = p.reaction_ms / 1e3, ts = 0.2;
  EXPECT_NEAR(p.s_h, 1.6 * (tr + ts), 1e-12);
  EXPECT_NEAR(p.s_r, 0.5 * tr, 1e-12);
  EXPECT_NEAR(p.s_s, 0.5 * 0.1, 1e-12);
  EXPECT_NEAR(p.c, 2 * 0.05, 1e-12);  // ceil(cbrt 2) = 2 voxels
  EXPECT_NEAR(p.z_d, 0.5 * std::sqrt(3.0) * 0.05 + 0.004, 1e-12);
  EXPECT_NEAR(p.z_r, 0.5 * 0.016, 1e-12);
  EXPECT_NEAR(p.total_m, p.s_h + p.s_r + p.s_s + p.c + p.z_d + p.z_r, 1e-12);
  // a robot at rest still needs the person's share
  const ProtectiveSeparation rest = protective_separation(timing(), g, 0);
  EXPECT_NEAR(rest.total_m, rest.s_h + rest.c + rest.z_d, 1e-12);
  // a field that came late, or after a gap, lengthens T_r by the difference
  EXPECT_NEAR(protective_separation(timing(), g, 0, 50 * kNsPerMs).reaction_ms, p.reaction_ms + 20, 1e-6);
  EXPECT_NEAR(protective_separation(timing(), g, 0, 0, 100 * kNsPerMs).reaction_ms, p.reaction_ms + 100 - 100.0 / 3,
              1e-6);
  EXPECT_DOUBLE_EQ(protective_separation(timing(), {0.05, 8, 0, 1.6}, 0).c, 0.10);  // cbrt 8 = 2
  EXPECT_DOUBLE_EQ(protective_separation(timing(), {0.05, 9, 0, 1.6}, 0).c, 0.15);  // 3
  EXPECT_NEAR(ray_error_m(0.5, 500, 3.0), 0.003, 1e-12);
}

TEST(Separation, SegmentAndBoxDistancesAreExact) {
  // parallel, crossing, skew and end-point cases
  EXPECT_NEAR(segment_distance({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}), 1.0, 1e-12);
  EXPECT_NEAR(segment_distance({-1, 0, 0}, {1, 0, 0}, {0, -1, 0.5}, {0, 1, 0.5}), 0.5, 1e-12);
  EXPECT_NEAR(segment_distance({0, 0, 0}, {1, 0, 0}, {2, 1, 0}, {3, 1, 0}), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(segment_distance({0, 0, 0}, {0, 0, 0}, {0, 0, 1}, {0, 0, 2}), 1.0, 1e-12);
  const Vec3 lo(1, 1, 1), hi(2, 2, 2);
  EXPECT_NEAR(segment_box_distance({0, 0, 0}, {0, 0, 3}, lo, hi), std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(segment_box_distance({1.5, 1.5, 0}, {1.5, 1.5, 0.5}, lo, hi), 0.5, 1e-6);
  EXPECT_NEAR(segment_box_distance({0, 1.5, 1.5}, {3, 1.5, 1.5}, lo, hi), 0.0, 1e-9);  // through it
  EXPECT_NEAR(segment_box_distance({3, 0, 1.5}, {3, 3, 1.5}, lo, hi), 1.0, 1e-6);
}

TEST(Separation, TheArmsNearestLinkSurfaceIsMeasured) {
  LinkCylinders arm;
  for (auto& l : arm.links) l = {{0, 0, 0}, {0, 0, 0.1}, 0.05};
  arm.links[3] = {{0.5, 0, 0.4}, {0.9, 0, 0.4}, 0.06};
  const ArmSeparation s = arm_separation(arm, Vec3(0.6, 0.3, 0.3), Vec3(0.7, 0.4, 0.8));
  EXPECT_EQ(s.link, 3);
  EXPECT_NEAR(s.distance_m, 0.3 - 0.06, 1e-6);
  // an upright body beside the same link
  const ArmSeparation b = arm_separation(arm, Cylinder{{0.7, -0.5, 0.2}, {0.7, -0.5, 0.7}, 0.05});
  EXPECT_EQ(b.link, 3);
  EXPECT_NEAR(b.distance_m, 0.5 - 0.06 - 0.05, 1e-9);
  // touching is 0, never negative
  EXPECT_DOUBLE_EQ(arm_separation(arm, Vec3(0.6, -0.01, 0.39), Vec3(0.7, 0.01, 0.41)).distance_m, 0.0);
}

TEST(Separation, APartOnTheTableIsNoIntruderButAnArmOrALargerBodyIs) {
  CellConfig c;
  c.table_height_m = 0;
  c.field.voxel_m = 0.05;
  c.tracker.target_max_width_m = 0.115;
  c.tracker.target_max_height_m = 0.125;
  // the belt's cylinder as the field sees it: three voxels wide, two high
  EXPECT_EQ(classify_field_region({0.80, -0.35, 0}, {0.95, -0.20, 0.10}, PartGate::of(c)), FieldRegion::kPart);
  // the same size, held above the table: a hand
  EXPECT_EQ(classify_field_region({0.80, -0.35, 0.3}, {0.95, -0.20, 0.40}, PartGate::of(c)), FieldRegion::kIntruder);
  // on the table but too large: an arm resting on it, or a box nobody ordered
  EXPECT_EQ(classify_field_region({0.80, -0.35, 0}, {1.10, -0.20, 0.10}, PartGate::of(c)), FieldRegion::kIntruder);
  EXPECT_EQ(classify_field_region({0.80, -0.35, 0}, {0.95, -0.20, 0.45}, PartGate::of(c)), FieldRegion::kIntruder);
}
