#include <gtest/gtest.h>

#include <random>

#include "manyeyes/geometry.hpp"
#include "manyeyes/rx130.hpp"

using namespace manyeyes;

namespace {
double rotation_error(const Mat3& a, const Mat3& b) { return Eigen::AngleAxisd(a.transpose() * b).angle(); }
}  // namespace

// FK -> IK -> FK over random reachable poses (seeded; change the seed to explore).
TEST(Rx130, InverseOfForwardReproducesThePose) {
  Rx130Kinematics kin;
  const auto& g = kin.geometry();
  std::mt19937 rng(20261214);
  int checked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Joints q;
    for (int i = 0; i < 6; ++i) q[i] = std::uniform_real_distribution<double>(g.lower[i] * 0.9, g.upper[i] * 0.9)(rng);
    if (std::abs(q[4]) < 0.1 || std::abs(q[2]) < 0.1) continue;  // keep clear of the singularities
    const Pose p = kin.forward(q);
    Joints seed = q;
    for (auto& s : seed) s += std::uniform_real_distribution<double>(-0.05, 0.05)(rng);
    const IkResult ik = kin.inverse(p, seed);
    ASSERT_EQ(ik.status, IkStatus::kOk) << "trial " << trial;
    const Pose back = kin.forward(ik.q);
    EXPECT_LT((back.position - p.position).norm(), 1e-9) << "trial " << trial;
    EXPECT_LT(rotation_error(back.rotation, p.rotation), 1e-9) << "trial " << trial;
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(ik.q[i], q[i], 1e-6) << "joint " << i << " trial " << trial;
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST(Rx130, ArmStraightUpIsTheSumOfTheLinks) {
  Rx130Kinematics kin;
  const auto& g = kin.geometry();
  const Pose p = kin.forward(Joints{});
  EXPECT_NEAR(p.position.z(), g.shoulder_height_m + g.upper_arm_m + g.forearm_m + g.wrist_to_flange_m + g.tool_length_m,
              1e-12);
  EXPECT_NEAR(p.position.head<2>().norm(), 0.0, 1e-12);
}

TEST(Rx130, RefusesAPoseOutOfReach) {
  Rx130Kinematics kin;
  Pose far{Vec3(3.0, 0.0, 0.5), tool_down_rotation()};
  const IkResult ik = kin.inverse(far, Joints{});
  EXPECT_EQ(ik.status, IkStatus::kOutOfReach);
  EXPECT_NE(ik.detail.find("reach"), std::string::npos);
}

TEST(Rx130, LinkCylindersChainFromBaseToTool) {
  Rx130Kinematics kin;
  const Joints q = {0.3, 0.4, 1.2, 0.1, 1.0, 0.2};
  const auto links = kin.links(q);
  for (std::size_t i = 1; i < links.links.size(); ++i)
    EXPECT_LT((links.links[i].a - links.links[i - 1].b).norm(), 1e-12) << i;
  EXPECT_LT((links.links.back().b - kin.forward(q).position).norm(), 1e-12);
}

TEST(AlterRotation, DecomposesIntoTheControllersOrder) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> a(-1.2, 1.2);
  for (int i = 0; i < 200; ++i) {
    const double rx = a(rng), ry = a(rng), rz = a(rng);
    const Mat3 r = alter_rotation(rx, ry, rz);
    double x, y, z;
    alter_angles(r, x, y, z);
    EXPECT_LT(rotation_error(alter_rotation(x, y, z), r), 1e-12);
  }
}

// Why the increment is decomposed as a matrix: sending yaw-pitch-roll differences as
// Alter angles lands on a different orientation.
TEST(AlterRotation, YprDifferencesAreNotAlterAngles) {
  auto ypr = [](double a, double b, double g) { return Mat3(rot_z(a) * rot_y(b) * rot_x(g)); };
  const Mat3 r0 = ypr(0.2, 0.3, 0.1), r1 = ypr(0.5, -0.2, 0.4);
  const Mat3 inc = r1 * r0.transpose();  // R_inc = R_i R_(i-1)^T
  double x, y, z;
  alter_angles(inc, x, y, z);
  EXPECT_LT(rotation_error(alter_rotation(x, y, z) * r0, r1), 1e-12);
  const Mat3 naive = alter_rotation(0.4 - 0.1, -0.2 - 0.3, 0.5 - 0.2) * r0;
  EXPECT_GT(rotation_error(naive, r1), 0.05);
}
