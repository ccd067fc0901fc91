#include "backend.hpp"

#include <chrono>
#include <stdexcept>

#ifdef NAVENV_HAVE_PROTOCOL
#include "navenv/protocol/client.hpp"
#endif

namespace navenv::apps {

namespace {
GroupIo io_of(StepBuffers& b, float* actions, int first) {
  GroupIo g;
  g.first = first;
  g.count = b.count;
  g.actions = actions;
  g.obs = b.obs.data();
  g.final_obs = b.final_obs.data();
  g.reward = b.reward.data();
  g.cost = b.cost.data();
  g.terminated = b.terminated.data();
  g.truncated = b.truncated.data();
  g.outcome = b.outcome.data();
  g.episode_return = b.episode_return.data();
  g.episode_cost = b.episode_cost.data();
  g.episode_min_clearance = b.episode_min_clearance.data();
  g.episode_length = b.episode_length.data();
  g.task_id = b.task_id.data();
  return g;
}
}  // namespace

InProcessBackend::InProcessBackend(const Scenario& sc, VecEnvConfig cfg, int groups) : sc_(sc), env_(sc, cfg) {
  if (groups < 1 || cfg.num_envs % groups != 0)
    throw std::invalid_argument("groups (" + std::to_string(groups) + ") must divide num_envs (" +
                                std::to_string(cfg.num_envs) + ")");
  const int per = cfg.num_envs / groups;
  bufs_.reserve(static_cast<std::size_t>(groups));
  for (int g = 0; g < groups; ++g) {
    bufs_.emplace_back(per, sc.obs_dim());
    actions_.emplace_back(static_cast<std::size_t>(per) * VecEnv::action_dim, 0.0f);
  }
  for (int g = 0; g < groups; ++g)
    io_.push_back(io_of(bufs_[static_cast<std::size_t>(g)], actions_[static_cast<std::size_t>(g)].data(), g * per));
  queue_.assign(static_cast<std::size_t>(groups) + 1, 0);
}

std::vector<float> InProcessBackend::action_low() const {
  const auto& v = sc_.config().vehicle;
  return {static_cast<float>(-v.a_max), static_cast<float>(-v.omega_max)};
}
std::vector<float> InProcessBackend::action_high() const {
  const auto& v = sc_.config().vehicle;
  return {static_cast<float>(v.a_max), static_cast<float>(v.omega_max)};
}
std::string InProcessBackend::describe() const {
  return "in-process VecEnv (" + std::to_string(num_envs()) + " envs, " + std::to_string(num_groups()) +
         " groups, sequential)";
}

void InProcessBackend::reset_all() {
  for (std::size_t g = 0; g < io_.size(); ++g) env_.reset(io_[g].first, io_[g].count, bufs_[g].view());
}

void InProcessBackend::submit_step(int g) {
  queue_[queue_end_ % queue_.size()] = g;
  ++queue_end_;
}

int InProcessBackend::collect() {
  if (queue_begin_ == queue_end_) throw std::logic_error("collect() with nothing submitted");
  const int g = queue_[queue_begin_ % queue_.size()];
  ++queue_begin_;
  const auto gi = static_cast<std::size_t>(g);
  env_.step(io_[gi].first, io_[gi].count, actions_[gi].data(), bufs_[gi].view());
  return g;
}

#ifdef NAVENV_HAVE_PROTOCOL
namespace {
class ServerBackend final : public Backend {
 public:
  ServerBackend(const std::string& name, double timeout_s)
      : client_(name, [&] {
          protocol::ClientOptions o;
          o.connect_timeout = std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
          return o;
        }()) {
    const auto& s = client_.spec();
    low_ = s.at("action_low").get<std::vector<float>>();
    high_ = s.at("action_high").get<std::vector<float>>();
    if (client_.action_dim() != 2 || low_.size() != 2 || high_.size() != 2)
      throw std::runtime_error("navenv server '" + name + "': action_dim " + std::to_string(client_.action_dim()) +
                               ", this learner drives 2 (a, omega)");
    for (int g = 0; g < client_.num_groups(); ++g) {
      const auto& v = client_.group(g);
      GroupIo io;
      io.first = v.first;
      io.count = v.count;
      io.actions = v.actions.data();
      io.obs = v.obs.data();
      io.final_obs = v.final_obs.data();
      io.reward = v.reward.data();
      io.cost = v.cost.data();
      io.terminated = v.terminated.data();
      io.truncated = v.truncated.data();
      io.outcome = v.outcome.data();
      io.episode_return = v.episode_return.data();
      io.episode_cost = v.episode_cost.data();
      io.episode_min_clearance = v.episode_min_clearance.data();
      io.episode_length = v.episode_length.data();
      io.task_id = v.task_id.data();
      io_.push_back(io);
    }
  }
  int num_envs() const override { return client_.num_envs(); }
  int num_groups() const override { return client_.num_groups(); }
  int obs_dim() const override { return client_.obs_dim(); }
  std::vector<float> action_low() const override { return low_; }
  std::vector<float> action_high() const override { return high_; }
  std::string describe() const override {
    return "navenv server '" + client_.name() + "' (pid " + std::to_string(client_.server_pid()) + ", " +
           std::to_string(num_envs()) + " envs, " + std::to_string(num_groups()) + " groups)";
  }
  const nlohmann::json* server_spec() const override { return &client_.spec(); }
  const GroupIo& group(int g) const override { return io_[static_cast<std::size_t>(g)]; }
  void reset_all() override { client_.reset(); }
  void submit_step(int g) override { client_.submit_step(g); }
  int collect() override { return client_.collect(); }
  int pending() const override { return client_.pending(); }

 private:
  protocol::Client client_;
  std::vector<float> low_, high_;
  std::vector<GroupIo> io_;
};
}  // namespace

std::unique_ptr<Backend> connect_server(const std::string& name, double timeout_s) {
  return std::make_unique<ServerBackend>(name, timeout_s);
}
bool have_protocol() { return true; }
#else
std::unique_ptr<Backend> connect_server(const std::string& name, double) {
  throw std::runtime_error("--server " + name + ": this build has no protocol library (navenv::protocol)");
}
bool have_protocol() { return false; }
#endif

}  // namespace navenv::apps
