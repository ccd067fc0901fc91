#pragma once
/// @file served_stepper.hpp
/// navenv::EnvStepper over a running navenv-server: the learner's groups double-buffer, so the
/// server steps one group while the learner computes another's actions.
#include <memory>
#include <string>

#include "navenv/env/env_stepper.hpp"
#include "navenv/protocol/client.hpp"

namespace navenv::protocol {

/// A client of server `name` as an EnvStepper. Refuses a server whose actions are not the
/// learners' two (a, omega) or whose autoreset is not same-step (the learners read a step's obs
/// as the next episode's first where one ended).
class ServedStepper final : public EnvStepper {
 public:
  /// Connects within `connect_timeout_s` seconds (protocol::Client's errors otherwise).
  ServedStepper(const std::string& name, double connect_timeout_s);
  int num_envs() const override { return client_.num_envs(); }
  int num_groups() const override { return client_.num_groups(); }
  int obs_dim() const override { return client_.obs_dim(); }
  const nlohmann::json& spec() const override { return client_.spec(); }
  std::string describe() const override;
  const GroupArrays& group(int g) const override { return client_.group(g); }
  void reset_all() override { client_.reset(); }
  void submit_step(int g) override { client_.submit_step(g); }
  int collect() override { return client_.collect(); }
  int pending() const override { return client_.pending(); }

 private:
  Client client_;
};

}  // namespace navenv::protocol
