#include "navenv/protocol/served_stepper.hpp"

#include <chrono>
#include <stdexcept>

namespace navenv::protocol {

namespace {
ClientOptions with_timeout(double seconds) {
  ClientOptions o;
  o.connect_timeout = std::chrono::milliseconds(static_cast<long>(seconds * 1000));
  return o;
}
}  // namespace

ServedStepper::ServedStepper(const std::string& name, double connect_timeout_s)
    : client_(name, with_timeout(connect_timeout_s)) {
  bounds_ = navenv::action_bounds(client_.spec(), "navenv server '" + name + "'");
  if (client_.action_dim() != 2 || bounds_.low.size() != 2)
    throw std::runtime_error("navenv server '" + name + "': action_dim " +
                             std::to_string(client_.action_dim()) +
                             ", this learner drives 2 (a, omega)");
  // A next-step server would feed the learner reset steps as transitions, a disabled one refuse.
  const std::string autoreset = client_.spec().value("autoreset", std::string("same-step"));
  if (autoreset != "same-step")
    throw std::runtime_error("navenv server '" + name + "': autoreset " + autoreset +
                             "; this learner needs same-step (start the server with "
                             "--autoreset same-step, the default)");
}

std::string ServedStepper::describe() const {
  return "navenv server '" + client_.name() + "' (pid " + std::to_string(client_.server_pid()) +
         ", " + std::to_string(num_envs()) + " envs, " + std::to_string(num_groups()) + " groups)";
}

}  // namespace navenv::protocol
