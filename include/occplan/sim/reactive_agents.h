// Reactive true agents for the closed loop (docs/simulation.md, "Reactive agents"): each agent
// keeps its logged path and its logged speed profile, but may fall behind its log. An agent
// whose way ahead is blocked — by the ego it can see, or by an agent that has fallen behind —
// brakes by the intelligent driver model (IDM) and waits; with nothing in its way it drives its
// log, exactly. Log replay, the default, never reacts: a replayed car runs into an ego that
// stopped for a hypothesis, which no driver would do.
#pragma once

#include <string>
#include <vector>

#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan::sim {

/// How the true agents move in the closed loop.
enum class AgentBehaviour {
  kReplay = 0,    ///< Every agent replays its logged track, whatever the ego does.
  kReactive = 1,  ///< ReactiveAgents: logged paths, braking for what blocks them.
};

/// "replay" or "reactive".
std::string AgentBehaviourName(AgentBehaviour behaviour);
/// Inverse of AgentBehaviourName; throws std::invalid_argument naming the value otherwise.
AgentBehaviour AgentBehaviourFromName(const std::string& name);

/// The intelligent driver model's parameters for one class of agent.
struct IdmParameters {
  /// Desired time gap to what blocks the agent's way [s].
  double time_headway_s = 1.0;
  /// Gap kept at standstill [m], centre travel left before the agent's box touches the blocker.
  double min_gap_m = 2.0;
  /// Largest acceleration when catching up with its logged speed [m/s²].
  double max_acceleration_mps2 = 2.0;
  /// Comfortable deceleration of the IDM's approach term [m/s²].
  double comfortable_deceleration_mps2 = 2.0;
  /// Hardest braking the agent can do [m/s²]: the IDM's deceleration is clamped to it.
  double max_deceleration_mps2 = 8.0;
};

/// Settings of the reactive agents.
struct ReactiveAgentOptions {
  /// Cars, trucks, buses (and agents of unknown class).
  IdmParameters vehicle{1.0, 2.0, 2.0, 2.0, 8.0};
  /// Cyclists.
  IdmParameters cyclist{1.0, 1.5, 1.5, 2.0, 6.0};
  /// Pedestrians: they wait closer and stop sooner.
  IdmParameters pedestrian{0.5, 0.8, 1.0, 1.5, 4.0};
  /// How far ahead along its logged path an agent looks for what blocks it [s of its log].
  double lookahead_s = 5.0;
  /// An agent brakes for the ego only when its line of sight from its centre to the ego's
  /// centre or a corner is clear of static obstacles and other vehicles: occlusion is mutual,
  /// so a car behind a parked van does not see the ego either. False: agents always see it.
  bool yield_only_when_seen = true;
  /// An agent this far behind its log [s] is an obstacle to the others (delayed traffic is
  /// off its log, so the agents behind it must brake for it). Agents on their log are not:
  /// their log is already consistent with each other.
  double delayed_after_s = 0.05;
};

/// Throws std::invalid_argument naming the field for a value that is not positive and finite.
void ValidateReactiveAgentOptions(const ReactiveAgentOptions& options);

/// The true agents of one episode, stepped together with the ego. Every agent has its own
/// clock τ [logged steps]: its state is the logged state at τ (interpolated), its velocity
/// scaled by the rate its clock runs at. Unhindered, τ advances one step per step; an agent
/// that brakes runs its clock slower, so that it stays on its path and keeps its logged
/// stops, and never gets ahead of its log.
class ReactiveAgents {
 public:
  /// Starts every agent on its log at `scene.current_index()` (the scene is shared, not
  /// copied). Throws std::invalid_argument for bad options or a scene without a uniform step.
  ReactiveAgents(const Scene& scene, ReactiveAgentOptions options);

  /// Moves every agent one scene step on, reacting to the world as it is now: the ego's box
  /// `ego_box` and velocity `ego_velocity` [m/s, scene frame] at the current step. Throws
  /// std::out_of_range at the scene's last step.
  void Advance(const OrientedBox& ego_box, const Vec2& ego_velocity);

  /// The scene step the agents are at.
  int step() const { return step_; }
  /// Track `index`'s state now (invalid where its log is; the ego's entry is not used).
  const AgentState& StateNow(int index) const { return now_[index]; }
  /// How far track `index` is behind its log now [s] (0 for an agent on its log).
  double DelayS(int index) const;
  /// The largest delay any agent has had so far [s].
  double max_delay_s() const { return max_delay_s_; }

  /// Every track as the agents drove it: the driven states up to the current step, then its
  /// log continued from its clock (what it would do, unhindered, from now on). The ego's track
  /// is the scene's, unchanged.
  std::vector<Track> TracksNow() const;
  /// The scene with TracksNow() and the current index at step().
  Scene SceneNow() const;

 private:
  Scene scene_;
  ReactiveAgentOptions options_;
  double step_s_ = 0.1;
  int step_ = 0;
  std::vector<double> clock_;                    ///< τ per track [logged steps].
  std::vector<double> speed_;                    ///< Current speed along the path [m/s].
  std::vector<AgentState> now_;                  ///< State per track at step_.
  std::vector<std::vector<AgentState>> driven_;  ///< Per track, states at steps 0 … step_.
  double max_delay_s_ = 0.0;
};

}  // namespace occplan::sim
