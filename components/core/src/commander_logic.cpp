#include "manyeyes/commander_logic.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "manyeyes/trajectory.hpp"

namespace manyeyes {

const char* to_string(CommandPhase p) {
  switch (p) {
    case CommandPhase::kWaiting:
      return "waiting";
    case CommandPhase::kFollowing:
      return "following";
    case CommandPhase::kLunging:
      return "lunging";
    case CommandPhase::kHolding:
      return "holding";
  }
  return "?";
}

CommanderLogic::CommanderLogic(const CommanderConfig& config, const LungeTiming& timing, double table_height_m)
    : config_(config), timing_(timing), table_z_(table_height_m) {}

void CommanderLogic::set_start(const Vec3& commanded) {
  commanded_ = commanded;
  started_ = true;
}

CommanderEvent CommanderLogic::on_track(const TrackEstimate& track, TimeNs now) {
  CommanderEvent ev;
  if (!started_ || !track.valid || phase_ == CommandPhase::kHolding) return ev;
  if (phase_ == CommandPhase::kWaiting) {
    phase_ = CommandPhase::kFollowing;
    follow_start_ = now;
  }
  // (3.1) from the estimate's stamp to now
  const Vec3 v(track.state[3], track.state[4], 0.0);  // the object rides on the table
  Vec3 x_t = present_position(track.state.head<3>(), v, ns_to_s(now - track.stamp));
  const double top = table_z_ + track.extent.z();
  // The lunge goes to the predicted x(t+Δi) (3.2-3.7) with either strategy. While following,
  // "predicted" holds over the same prediction, "measured" over the last measured position
  // x(t−Δl−Δk), the estimate at its stamp: it only moves where the object has been, and its
  // lunge is the longer for it (the seed's two strategies, section 3.3).
  Vec3 aim = Vec3::Zero();  // the plan's x_t: its goal is (3.2) from it (or it, measured)
  bool predicts = true;
  auto plan_to = [&](double z, bool lunge) {
    const Vec3 offset = lunge ? Vec3::Zero() : config_.approach_offset;
    if (config_.strategy == "measured" && !lunge) {
      aim = track.state.head<3>() + offset;
      aim.z() = z;
      predicts = false;
      return plan_to_measured(aim, commanded_, timing_);
    }
    aim = x_t + offset;
    aim.z() = z;
    predicts = true;
    return config_.lunge_steps == "smallest" ? plan_intercept_smallest(aim, v, commanded_, timing_)
                                             : plan_intercept(aim, v, commanded_, timing_);
  };
  if (phase_ == CommandPhase::kFollowing && ns_to_s(now - follow_start_) >= config_.follow_s) {
    // lunge only on an estimate whose uncertainty at the impact fits the bowl
    const LungePlan lunge = plan_to(table_z_ + config_.rim_clearance_m, true);
    const double sigma = impact_sigma(track, ns_to_s(now - track.stamp) + lunge.impact_in_s);
    if (sigma <= config_.max_impact_sigma_m) {
      phase_ = CommandPhase::kLunging;
      lunge_start_ = now;
    } else {
      ++deferred_;
    }
  }
  const bool lunging = phase_ == CommandPhase::kLunging;
  plan_ = plan_to(lunging ? table_z_ + config_.rim_clearance_m : top + config_.hover_height_m, lunging);
  impact_sigma_m_ = impact_sigma(track, ns_to_s(now - track.stamp) + plan_.impact_in_s);
  queue_.clear();
  if (!plan_.feasible) {
    ev.constraint_violated = true;
    ev.axis = plan_.violating_axis;
    ev.speed_m_s = plan_.violating_speed;
    ev.limit_m_s = timing_.d_max_m / timing_.dc_s;
    return ev;  // hold where we are rather than chase what cannot be caught
  }
  auto refuse_too_long = [&] {
    ++plans_refused_;
    ev.plan_too_long = true;
    ev.plan_steps = plan_.steps;
    return ev;  // hold: the queue stays empty
  };
  if (plan_.steps > kMaxPlanSteps) return refuse_too_long();
  // Paul's transitions (blend_t_acc_s): the goal leaves its present velocity by case 2 and
  // reaches the plan's goal at the same Alter as (3.7)'s constant steps; on an axis the object
  // does not move on (the height) it comes to rest there by case 3, on the others it moves on
  // and stops past it only if no replan comes first. The blends can make the straight part
  // faster; where that would pass d on an axis, or the plan is shorter than the two blends at
  // their full 2 t_acc, the plan takes more Alters, and its goal by (3.2) the object's place
  // that much later: the fewest with which every Alter fits.
  const Vec3 v0 = last_step_ / timing_.dc_s;
  const int min_steps = static_cast<int>(std::ceil(4 * config_.blend_t_acc_s / timing_.dc_s - 1e-9));
  const std::array<bool, 3> rest_at_goal = {v.x() == 0, v.y() == 0, v.z() == 0};
  const int planned = plan_.steps;
  // the plan with n Alters and its Alters, if every one is within d
  auto stream = [&](int n) -> std::optional<std::vector<Vec3>> {
    if (n != plan_.steps) {
      plan_.steps = n;
      plan_.impact_in_s = timing_.dc_s * (n - 1) + timing_.df_s;
      if (predicts) plan_.impact = impact_point(aim, v, n, timing_);
      plan_.step = (plan_.impact - commanded_) / n;
    }
    std::vector<Vec3> steps =
        blended_steps(v0, plan_.impact - commanded_, n, timing_.dc_s, config_.blend_t_acc_s, rest_at_goal);
    double longest = 0;
    for (const Vec3& a : steps) longest = std::max(longest, a.cwiseAbs().maxCoeff());
    if (longest > timing_.d_max_m * (1 + 1e-9)) return std::nullopt;
    return steps;
  };
  // Fitting is monotone in N: (3.6) holds, so each Alter more gains d - Δc|v| on every axis,
  // and the blends' own steps lie between the goal's velocity and the straight part's. So a
  // doubling search and then bisection find the same fewest Alters as one at a time would, in
  // O(log N) plans (a plan near (3.6)'s limit may need thousands more, each of them O(N)).
  int bad = std::max(planned, min_steps) - 1;  // shorter than the blends: never taken
  std::optional<std::vector<Vec3>> fit = stream(bad + 1);
  if (!fit) {
    ++bad;
    int good = -1;
    for (int grow = 1; good < 0;) {
      const int n = std::min(bad + grow, kMaxPlanSteps);
      if (n > bad && stream(n)) {
        good = n;
      } else {
        if (n <= bad || n == kMaxPlanSteps) {  // none fits within kMaxPlanSteps
          stream(kMaxPlanSteps);
          plans_lengthened_ += kMaxPlanSteps - planned;
          return refuse_too_long();
        }
        bad = n;
        grow *= 2;
      }
    }
    while (good - bad > 1) {
      const int mid = bad + (good - bad) / 2;
      (stream(mid) ? good : bad) = mid;
    }
    fit = stream(good);
  }
  queue_.assign(fit->begin(), fit->end());
  plans_lengthened_ += plan_.steps - planned;
  if (plan_.steps != planned) impact_sigma_m_ = impact_sigma(track, ns_to_s(now - track.stamp) + plan_.impact_in_s);
  return ev;
}

void CommanderLogic::lose_track() {
  queue_.clear();
  for (const Vec3& s : stopping_alters(last_step_, timing_.dc_s, std::max(timing_.stop_t_acc_s, timing_.dc_s)))
    queue_.push_back(s);
  if (started_ && phase_ != CommandPhase::kHolding) phase_ = CommandPhase::kWaiting;
}

void CommanderLogic::resync(const Vec3& robot_goal) {
  queue_.clear();
  last_step_ = Vec3::Zero();
  commanded_ = robot_goal;
  // a lunge that has come down (holding) is done: the task is not started again
  if (started_ && phase_ != CommandPhase::kHolding) phase_ = CommandPhase::kWaiting;
}

double CommanderLogic::impact_sigma(const TrackEstimate& track, double ahead_s) {
  double worst = 0;
  for (int i = 0; i < 2; ++i) {  // x, y: position i, velocity i + 3
    const Mat6& p = track.covariance;
    const double var = p(i, i) + 2 * ahead_s * p(i, i + 3) + ahead_s * ahead_s * p(i + 3, i + 3);
    worst = std::max(worst, std::sqrt(std::max(var, 0.0)));
  }
  return worst;
}

Vec3 CommanderLogic::next_step() {
  if (queue_.empty()) {
    last_step_ = Vec3::Zero();
    return Vec3::Zero();
  }
  const Vec3 s = queue_.front();
  queue_.pop_front();
  commanded_ += s;
  last_step_ = s;
  // Once the bowl's commanded height reaches the table the lunge is committed: the rest of
  // the last plan runs out and no later estimate re-plans it. (Eq. 3.5 takes |x_t - x_(t-Δq)|,
  // so with the goal ahead of the object its N always spans more than one Δq and the queue
  // would never run dry on its own.)
  if (phase_ == CommandPhase::kLunging && std::abs(commanded_.z() - (table_z_ + config_.rim_clearance_m)) < 1e-6)
    phase_ = CommandPhase::kHolding;
  return s;
}

}  // namespace manyeyes
