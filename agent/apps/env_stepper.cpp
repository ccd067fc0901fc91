#include "env_stepper.hpp"

#include <chrono>
#include <stdexcept>

#ifdef NAVENV_HAVE_PROTOCOL
#include "navenv/protocol/client.hpp"
#endif

namespace navenv::apps {

InProcessStepper::InProcessStepper(const Scenario& sc, VecEnvConfig cfg, int groups)
    : env_(sc, cfg), spec_(env_spec_json(sc)) {
  if (groups < 1 || cfg.num_envs % groups != 0)
    throw std::invalid_argument("groups (" + std::to_string(groups) + ") must divide num_envs (" +
                                std::to_string(cfg.num_envs) + ")");
  bounds_ = navenv::action_bounds(spec_, "in-process env");
  const int per = cfg.num_envs / groups;
  const auto n = static_cast<std::size_t>(groups);
  bufs_.reserve(n);
  actions_.reserve(n);
  for (int g = 0; g < groups; ++g) {
    bufs_.emplace_back(per, sc.obs_dim());
    actions_.emplace_back(static_cast<std::size_t>(per) * VecEnv::action_dim, 0.0f);
    GroupArrays a;
    a.group = g;
    a.first = g * per;
    a.count = per;
    a.obs_dim = sc.obs_dim();
    a.action_dim = VecEnv::action_dim;
    a.actions = actions_.back().data();
    a.out = bufs_.back().view();
    groups_.push_back(a);
  }
  queue_.assign(n + 1, 0);
}

std::string InProcessStepper::describe() const {
  return "in-process VecEnv (" + std::to_string(num_envs()) + " envs, " +
         std::to_string(num_groups()) + " groups, sequential)";
}

void InProcessStepper::reset_all() {
  for (const GroupArrays& a : groups_) env_.reset(a.first, a.count, a.out);
}

void InProcessStepper::submit_step(int g) {
  queue_[queue_end_ % queue_.size()] = g;
  ++queue_end_;
}

int InProcessStepper::collect() {
  if (queue_begin_ == queue_end_) throw std::logic_error("collect() with nothing submitted");
  const int g = queue_[queue_begin_ % queue_.size()];
  ++queue_begin_;
  const GroupArrays& a = groups_[static_cast<std::size_t>(g)];
  env_.step(a.first, a.count, a.actions, a.out);
  return g;
}

#ifdef NAVENV_HAVE_PROTOCOL
namespace {
class ServerStepper final : public EnvStepper {
 public:
  ServerStepper(const std::string& name, double timeout_s)
      : client_(name, [&] {
          protocol::ClientOptions o;
          o.connect_timeout = std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
          return o;
        }()) {
    bounds_ = navenv::action_bounds(client_.spec(), "navenv server '" + name + "'");
    if (client_.action_dim() != 2 || bounds_.low.size() != 2)
      throw std::runtime_error("navenv server '" + name + "': action_dim " +
                               std::to_string(client_.action_dim()) +
                               ", this learner drives 2 (a, omega)");
    // The learners read a step's obs as the next episode's first where one ended (same-step);
    // a next-step server would feed them reset steps as transitions, a disabled one refuse.
    const std::string autoreset = client_.spec().value("autoreset", std::string("same-step"));
    if (autoreset != "same-step")
      throw std::runtime_error("navenv server '" + name + "': autoreset " + autoreset +
                               "; this learner needs same-step (start the server with "
                               "--autoreset same-step, the default)");
  }
  int num_envs() const override { return client_.num_envs(); }
  int num_groups() const override { return client_.num_groups(); }
  int obs_dim() const override { return client_.obs_dim(); }
  const nlohmann::json& spec() const override { return client_.spec(); }
  bool served() const override { return true; }
  std::string describe() const override {
    return "navenv server '" + client_.name() + "' (pid " + std::to_string(client_.server_pid()) +
           ", " + std::to_string(num_envs()) + " envs, " + std::to_string(num_groups()) +
           " groups)";
  }
  const GroupArrays& group(int g) const override { return client_.group(g); }
  void reset_all() override { client_.reset(); }
  void submit_step(int g) override { client_.submit_step(g); }
  int collect() override { return client_.collect(); }
  int pending() const override { return client_.pending(); }

 private:
  protocol::Client client_;
};
}  // namespace

std::unique_ptr<EnvStepper> connect_server(const std::string& name, double timeout_s) {
  return std::make_unique<ServerStepper>(name, timeout_s);
}
bool have_protocol() { return true; }
#else
std::unique_ptr<EnvStepper> connect_server(const std::string& name, double) {
  throw std::runtime_error("--server " + name +
                           ": this build has no protocol library (navenv::protocol)");
}
bool have_protocol() { return false; }
#endif

}  // namespace navenv::apps
