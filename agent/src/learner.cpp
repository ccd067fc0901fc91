#include "navenv/agent/learner.hpp"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <span>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include "helper_thread.hpp"
#include "navenv/agent/gae.hpp"
#include "navenv/agent/losses.hpp"
#include "navenv/util/fnv1a.hpp"

namespace navenv::agent {

namespace {
std::vector<int> sizes(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> s{in};
  s.insert(s.end(), hidden.begin(), hidden.end());
  s.push_back(out);
  return s;
}
std::size_t sz(long long n) { return static_cast<std::size_t>(n); }
constexpr std::uint64_t kInitStream = 0x1417'0000ULL;  // RNG stream of the weight init

// Per-minibatch losses summed over an update; UpdateStats reports their means.
struct LossSums {
  double pg = 0, v = 0, c = 0, ent = 0, kl = 0, cf = 0;
  void add(const PolicyLossStats& ps, double v_loss, double c_loss) {
    pg += ps.pg_loss;
    v += v_loss;
    c += c_loss;
    ent += ps.entropy;
    kl += ps.approx_kl;
    cf += ps.clipfrac;
  }
  void write_means(UpdateStats& st) const {
    const double n = std::max(1, st.minibatches);
    st.pg_loss = pg / n;
    st.v_loss = v / n;
    st.c_loss = c / n;
    st.entropy = ent / n;
    st.approx_kl = kl / n;
    st.clipfrac = cf / n;
  }
};

// Early stop: the update ends after a minibatch whose KL passes target_kl (0 turns it off).
bool kl_exceeded(const AgentConfig& c, double approx_kl) {
  return c.target_kl > 0 && approx_kl > c.target_kl;
}

// The first non-finite value of `v`, as "name[i] = value", or "".
std::string first_non_finite(std::span<const float> v, const char* name) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      return std::string(name) + "[" + std::to_string(i) + "] = " + std::to_string(v[i]);
  return "";
}

// Validates before any member allocates: a batch of terabytes is refused with its size, not met
// with std::bad_alloc.
const AgentConfig& preflight(const AgentConfig& c, int obs_dim, std::size_t act_dim) {
  validate(c, "config");
  if (obs_dim < 1 || obs_dim > (1 << 20))
    throw std::runtime_error("learner: obs_dim " + std::to_string(obs_dim) +
                             " outside [1, 1048576]");
  if (act_dim < 1 || act_dim > 16)
    throw std::runtime_error("learner: " + std::to_string(act_dim) +
                             " action dimensions, expected 1 to 16");
  // Floats per sample of the rollout storage (see the constructor) plus the minibatch buffers.
  const double B = static_cast<double>(c.num_envs) * c.rollout_steps;
  const double A = static_cast<double>(act_dim), D = obs_dim;
  const double bytes = 4.0 * (B * (D + A + 13) + B / c.num_minibatches * (D + 2.0 * A + 9));
  const double page = static_cast<double>(::sysconf(_SC_PAGESIZE));
  const double phys = page * static_cast<double>(::sysconf(_SC_PHYS_PAGES));
  if (phys > 0 && bytes > phys) {
    char msg[320];
    std::snprintf(msg, sizeof msg,
                  "config: num_envs %d x rollout_steps %d x obs_dim %d needs %.1f GiB of rollout "
                  "storage, more than this machine's %.1f GiB of memory",
                  c.num_envs, c.rollout_steps, obs_dim, bytes / (1 << 30), phys / (1 << 30));
    throw std::runtime_error(msg);
  }
  return c;
}
}  // namespace

Learner::HelperSlot::HelperSlot(bool enabled) {
  if (enabled) thread_ = std::make_unique<HelperThread>();
}
Learner::HelperSlot::HelperSlot(const HelperSlot& o) : HelperSlot(o.thread_ != nullptr) {}
Learner::HelperSlot::~HelperSlot() = default;

Learner::Learner(AgentConfig cfg, int obs_dim, std::vector<float> act_low,
                 std::vector<float> act_high)
    : policy(obs_dim, act_low, act_high, preflight(cfg, obs_dim, act_low.size()).actor_hidden,
             cfg.init_log_std, cfg.norm_obs, cfg.obs_clip,
             std::max(cfg.num_envs, cfg.minibatch_size())),
      critic(sizes(obs_dim, cfg.critic_hidden, 1), std::max(cfg.num_envs, cfg.minibatch_size())),
      cost_critic(sizes(obs_dim, cfg.critic_hidden, 1),
                  std::max(cfg.num_envs, cfg.minibatch_size())),
      actor_opt(policy.net.params().size()),
      critic_opt(critic.params().size()),
      cost_opt(cost_critic.params().size()),
      lagrange(cfg),
      reward_scaler(cfg.num_envs, cfg.norm_reward, cfg.gamma, cfg.reward_clip),
      cfg_(std::move(cfg)),
      rollout_steps_(cfg_.rollout_steps),
      num_envs_(cfg_.num_envs),
      act_dim_(static_cast<int>(act_low.size())),
      obs_dim_(obs_dim),
      helper_(cfg_.update_threads == 2) {
  validate(cfg_, "config");
  navenv::Rng init(cfg_.seed, kInitStream);
  policy.net.init_orthogonal(init, std::sqrt(2.0), 0.01);
  critic.init_orthogonal(init, std::sqrt(2.0), 1.0);
  cost_critic.init_orthogonal(init, std::sqrt(2.0), 1.0);

  const long long B = static_cast<long long>(rollout_steps_) * num_envs_, M = cfg_.minibatch_size();
  steps_recorded_.assign(sz(num_envs_), 0);
  bootstrapped_.assign(sz(num_envs_), 0);
  noise_.assign(sz(static_cast<long long>(num_envs_) * act_dim_), 0.f);
  noise_fresh_.assign(sz(num_envs_), 1);
  obs_normalized_.assign(sz(B * obs_dim_), 0.f);
  act_unclipped_.assign(sz(B * act_dim_), 0.f);
  logprob_.assign(sz(B), 0.f);
  values_.assign(sz(B + num_envs_), 0.f);
  cost_values_.assign(sz(B + num_envs_), 0.f);
  final_values_.assign(sz(B), 0.f);
  final_cost_values_.assign(sz(B), 0.f);
  for (auto* v : {&rewards_, &costs_, &advantages_, &returns_, &cost_advantages_, &cost_returns_})
    v->assign(sz(B), 0.f);
  terminated_.assign(sz(B), 0);
  truncated_.assign(sz(B), 0);
  scratch_obs_.assign(sz(static_cast<long long>(num_envs_) * obs_dim_), 0.f);
  scratch_values_.assign(sz(num_envs_), 0.f);
  scratch_done_.assign(sz(num_envs_), 0);
  scratch_idx_.assign(sz(num_envs_), 0);
  perm_.resize(sz(B));
  mb_obs_.assign(sz(M * obs_dim_), 0.f);
  mb_act_.assign(sz(M * act_dim_), 0.f);
  mb_grad_mean_.assign(sz(M * act_dim_), 0.f);
  for (auto* v :
       {&mb_logprob_, &mb_advantages_, &mb_cost_advantages_, &mb_returns_, &mb_old_values_,
        &mb_cost_returns_, &mb_old_cost_values_, &mb_grad_value_, &mb_grad_cost_value_})
    v->assign(sz(M), 0.f);
  mb_mean_.assign(sz(M * act_dim_), 0.f);
  mb_value_.assign(sz(M), 0.f);
  mb_cost_value_.assign(sz(M), 0.f);
  const int half = static_cast<int>(M - M / 2);  // the larger half
  for (int i = 0; i < 3; ++i) {
    for (auto& ws : halves_[i].ws) ws = net(i).make_workspace(half);
    halves_[i].grads1.assign(net(i).params().size(), 0.f);
  }
  obs_delta_ = RunningMeanStd(obs_dim_);
  ret_delta_ = RunningMeanStd(1);
  restart_rollout();
}

void Learner::set_collective(Collective& c) {
  comm_ = &c;
  restart_rollout();
}

void Learner::restart_rollout() {
  // Steps of an unfinished rollout were counted by act(); they are not trained on.
  global_step_ -= pending_steps();
  std::fill(steps_recorded_.begin(), steps_recorded_.end(), 0);
  std::fill(bootstrapped_.begin(), bootstrapped_.end(), 0);
  std::fill(noise_fresh_.begin(), noise_fresh_.end(), 1);
  obs_base_ = policy.norm.rms;
  ret_base_ = reward_scaler.rms;
  obs_delta_.clear();
  ret_delta_.clear();
  seed_rng();
}

void Learner::set_counters(std::int64_t global_step, std::int64_t iteration) {
  global_step_ = global_step;
  iteration_ = iteration;
}

std::int64_t Learner::pending_steps() const {
  std::int64_t n = 0;
  for (int s : steps_recorded_) n += s;
  return n * comm_->size();
}

void Learner::seed_rng() {
  rng_ = navenv::Rng(rank_seed(cfg_.seed, comm_->rank()), static_cast<std::uint64_t>(iteration_));
}

namespace {
// The bytes of arrays of floats and doubles, fed to util's FNV-1a.
struct Fnv : navenv::Fnv1a {
  template <class T>
  void add(std::span<const T> v) {
    bytes(v.data(), v.size_bytes());
  }
  void add(const RunningMeanStd& r) {
    add(std::span<const double>(&r.count, 1));
    add(std::span<const double>(r.mean));
    add(std::span<const double>(r.var));
  }
};
}  // namespace

std::uint64_t Learner::state_checksum() const {
  Fnv f;
  for (const Mlp<float>* net : {&policy.net, &critic, &cost_critic}) f.add(net->params());
  for (const Adam<float>* o : {&actor_opt, &critic_opt, &cost_opt}) {
    f.add(std::span<const float>(o->m));
    f.add(std::span<const float>(o->v));
  }
  f.add(policy.norm.rms);
  f.add(reward_scaler.rms);
  f.add(std::span<const double>(&lagrange.lambda, 1));
  return f.h;
}

void Learner::values_of(Mlp<float>& net, const float* obs_n, int n, float* out) {
  const auto v = net.forward(obs_n, n);
  std::copy(v.data(), v.data() + n, out);
}

void Learner::act(int first, int count, const float* obs, float* actions) {
  assert(first >= 0 && count >= 1 && first + count <= num_envs_);
  const int t = steps_recorded_[sz(first)];
  assert(t < rollout_steps_);
  const std::ptrdiff_t col = static_cast<std::ptrdiff_t>(t) * num_envs_ + first;
  float* on = obs_normalized_.data() + col * obs_dim_;
  policy.norm.update(obs, count);
  if (comm_->size() > 1 && policy.norm.enabled) obs_delta_.update(obs, count, obs_dim_);
  policy.norm.normalize(obs, count, on);
  const auto mean = policy.net.forward(on, count);
  const float* log_std = policy.log_std();
  float* u = act_unclipped_.data() + col * act_dim_;
  const auto rho = static_cast<float>(cfg_.noise_correlation);
  const float innov = std::sqrt(1.0f - rho * rho);
  for (int j = 0; j < count; ++j) {
    const float* mu = mean.data() + static_cast<std::ptrdiff_t>(j) * act_dim_;
    float* uj = u + static_cast<std::ptrdiff_t>(j) * act_dim_;
    // The marginal of e is N(0, 1) at every step, so the log-prob below is the action's (the
    // approximation gSDE makes when it holds its noise for several steps). rho = 0 draws afresh.
    float* e = noise_.data() + static_cast<std::ptrdiff_t>(first + j) * act_dim_;
    const bool fresh = rho == 0.0f || noise_fresh_[sz(first + j)] != 0;
    for (int k = 0; k < act_dim_; ++k) {
      const auto xi = static_cast<float>(rng_.normal());
      e[k] = fresh ? xi : rho * e[k] + innov * xi;
      uj[k] = mu[k] + std::exp(log_std[k]) * e[k];
    }
    noise_fresh_[sz(first + j)] = 0;
    logprob_[sz(col + j)] = gaussian_log_prob(mu, log_std, uj, act_dim_);
  }
  policy.to_env(u, count, actions);
  values_of(critic, on, count, values_.data() + col);
  if (cfg_.uses_cost()) values_of(cost_critic, on, count, cost_values_.data() + col);
  for (int i = first; i < first + count; ++i) {
    assert(steps_recorded_[sz(i)] == t);
    ++steps_recorded_[sz(i)];
  }
  global_step_ += static_cast<std::int64_t>(count) * comm_->size();
}

void Learner::record(int first, int count, const float* reward, const float* cost,
                     const std::uint8_t* terminated, const std::uint8_t* truncated,
                     const float* final_obs) {
  const int t = steps_recorded_[sz(first)] - 1;
  assert(t >= 0 && t < rollout_steps_);
  const std::ptrdiff_t col = static_cast<std::ptrdiff_t>(t) * num_envs_ + first;
  int n_boot = 0;
  for (int j = 0; j < count; ++j) {
    scratch_done_[sz(j)] = static_cast<std::uint8_t>(terminated[j] || truncated[j]);
    if (scratch_done_[sz(j)]) noise_fresh_[sz(first + j)] = 1;
    terminated_[sz(col + j)] = terminated[j] ? 1 : 0;
    truncated_[sz(col + j)] = truncated[j] ? 1 : 0;
    costs_[sz(col + j)] = cost[j];
    if (truncated[j] && !terminated[j]) scratch_idx_[sz(n_boot++)] = j;
  }
  reward_scaler.scale(first, count, reward, scratch_done_.data(), rewards_.data() + col,
                      comm_->size() > 1 ? &ret_delta_ : nullptr);
  if (n_boot == 0) return;
  // Truncated episodes bootstrap from V(final observation), normalised with today's statistics.
  for (int b = 0; b < n_boot; ++b)
    policy.norm.normalize(final_obs + static_cast<std::ptrdiff_t>(scratch_idx_[sz(b)]) * obs_dim_,
                          1, scratch_obs_.data() + static_cast<std::ptrdiff_t>(b) * obs_dim_);
  values_of(critic, scratch_obs_.data(), n_boot, scratch_values_.data());
  for (int b = 0; b < n_boot; ++b)
    final_values_[sz(col + scratch_idx_[sz(b)])] = scratch_values_[sz(b)];
  if (cfg_.uses_cost()) {
    values_of(cost_critic, scratch_obs_.data(), n_boot, scratch_values_.data());
    for (int b = 0; b < n_boot; ++b)
      final_cost_values_[sz(col + scratch_idx_[sz(b)])] = scratch_values_[sz(b)];
  }
}

void Learner::bootstrap(int first, int count, const float* obs) {
  for (int i = first; i < first + count; ++i) {
    assert(steps_recorded_[sz(i)] == rollout_steps_);
    bootstrapped_[sz(i)] = 1;
  }
  policy.norm.normalize(obs, count, scratch_obs_.data());
  const std::ptrdiff_t col = static_cast<std::ptrdiff_t>(rollout_steps_) * num_envs_ + first;
  values_of(critic, scratch_obs_.data(), count, values_.data() + col);
  if (cfg_.uses_cost())
    values_of(cost_critic, scratch_obs_.data(), count, cost_values_.data() + col);
}

bool Learner::rollout_complete() const {
  for (int i = 0; i < num_envs_; ++i)
    if (steps_recorded_[sz(i)] != rollout_steps_ || !bootstrapped_[sz(i)]) return false;
  return true;
}

UpdateStats Learner::update(std::optional<double> mean_episode_cost) {
  assert(rollout_complete());
  const auto t0 = std::chrono::steady_clock::now();
  UpdateStats st;
  merge_statistics();
  if (cfg_.uses_cost() && mean_episode_cost) lagrange.update(*mean_episode_cost);
  st.lambda = lagrange.lambda;
  compute_advantages();
  st.learning_rate = annealed_learning_rate();

  std::iota(perm_.begin(), perm_.end(), 0);
  LossSums sums;
  for (int epoch = 0; epoch < cfg_.update_epochs && !st.kl_stop; ++epoch) {
    ++st.epochs;
    shuffle_rollout();
    for (int mb = 0; mb < cfg_.num_minibatches && !st.kl_stop; ++mb) {
      gather_minibatch(mb);
      normalize_advantages(st.lambda);
      const PolicyLossStats ps = train_minibatch(st.learning_rate);
      if (epoch == 0 && mb == 0) {
        st.first_ratio_min = ps.ratio_min;
        st.first_ratio_max = ps.ratio_max;
      }
      sums.add(ps, mb_value_loss_, mb_cost_loss_);
      ++st.minibatches;
      st.kl_stop = kl_exceeded(cfg_, ps.approx_kl);
    }
  }
  // The KL is already the ranks' mean (the early stop needs it); the other losses become it here.
  double local[] = {sums.pg, sums.v, sums.c, sums.ent, sums.cf};
  comm_->sum(local, std::size(local));
  const double R = comm_->size();
  sums.pg = local[0] / R;
  sums.v = local[1] / R;
  sums.c = local[2] / R;
  sums.ent = local[3] / R;
  sums.cf = local[4] / R;
  sums.write_means(st);
  check_finite(st);
  st.explained_variance =
      explained_variance(values_.data(), returns_.data(), rollout_steps_ * num_envs_);
  start_next_rollout();

  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double samples = st.minibatches * static_cast<double>(cfg_.minibatch_size());
  st.samples_per_second = st.seconds > 0 ? samples / st.seconds : 0.0;
  return st;
}

// A diverged update (too high a learning rate, exploding values) leaves NaN or inf in the
// weights; it stops training here, before anything saves them.
void Learner::check_finite(const UpdateStats& st) const {
  std::string what;
  const double losses[] = {st.pg_loss, st.v_loss, st.c_loss, st.entropy};
  const char* loss_names[] = {"pg_loss", "v_loss", "c_loss", "entropy"};
  for (int k = 0; k < 4 && what.empty(); ++k)
    if (!std::isfinite(losses[k]))
      what = std::string(loss_names[k]) + " = " + std::to_string(losses[k]);
  if (what.empty()) what = first_non_finite(policy.net.params(), "actor parameter");
  if (what.empty()) what = first_non_finite(critic.params(), "critic parameter");
  if (what.empty()) what = first_non_finite(cost_critic.params(), "cost critic parameter");
  if (what.empty() && !std::isfinite(lagrange.lambda))
    what = "lambda = " + std::to_string(lagrange.lambda);
  if (what.empty()) return;
  throw NonFiniteError(
      "iteration " + std::to_string(iteration_ + 1) + ": training diverged, non-finite " + what +
      " after the update (learning rate " + std::to_string(st.learning_rate) + ")");
}

// Every rank's samples since the last merge join the merged statistics, in rank order, so all
// ranks normalise the same way from here on (a single process has nothing to merge).
void Learner::merge_statistics() {
  if (comm_->size() == 1) return;
  auto merge = [&](RunningMeanStd& base, RunningMeanStd& delta, RunningMeanStd& live) {
    const std::size_t d = static_cast<std::size_t>(base.dim), w = 1 + 2 * d;
    std::vector<double> mine(w);
    mine[0] = delta.count;
    std::copy(delta.mean.begin(), delta.mean.end(), mine.begin() + 1);
    std::copy(delta.var.begin(), delta.var.end(), mine.begin() + 1 + static_cast<long>(d));
    const std::vector<double> all = comm_->allgather(mine.data(), w);
    for (int r = 0; r < comm_->size(); ++r) {
      const double* p = all.data() + static_cast<std::size_t>(r) * w;
      base.merge_moments(p[0], p + 1, p + 1 + d);
    }
    live = base;
    delta.clear();
  };
  if (policy.norm.enabled) merge(obs_base_, obs_delta_, policy.norm.rms);
  if (reward_scaler.enabled) merge(ret_base_, ret_delta_, reward_scaler.rms);
}

// GAE of the reward and, for LPPO, of the cost, over the whole rollout.
void Learner::compute_advantages() {
  compute_gae(rollout_steps_, num_envs_, rewards_.data(), values_.data(), final_values_.data(),
              terminated_.data(), truncated_.data(), cfg_.gamma, cfg_.gae_lambda,
              advantages_.data(), returns_.data());
  if (cfg_.uses_cost())
    compute_gae(rollout_steps_, num_envs_, costs_.data(), cost_values_.data(),
                final_cost_values_.data(), terminated_.data(), truncated_.data(), cfg_.cost_gamma,
                cfg_.gae_lambda, cost_advantages_.data(), cost_returns_.data());
}

// Linear decay to 0 at total_steps, taken at the step this rollout started from.
double Learner::annealed_learning_rate() const {
  const std::int64_t rollout_start =
      global_step_ - static_cast<std::int64_t>(rollout_steps_) * num_envs_ * comm_->size();
  double lr = cfg_.learning_rate;
  if (cfg_.anneal_lr)
    lr *= std::max(
        0.0, 1.0 - static_cast<double>(rollout_start) / static_cast<double>(cfg_.total_steps));
  return lr;
}

// Fisher-Yates with our own RNG, not std::shuffle: same bytes with every standard library.
void Learner::shuffle_rollout() {
  for (int i = rollout_steps_ * num_envs_ - 1; i > 0; --i) {
    const auto j = static_cast<long long>(rng_.below(static_cast<std::uint64_t>(i) + 1));
    std::swap(perm_[sz(i)], perm_[sz(j)]);
  }
}

// Copies the per-sample scalars of rollout columns perm_[mb * M, mb * M + M) into the minibatch
// buffers; their observations and actions are gathered by each update thread for its own half
// (gather_columns, in the forward phase), where they are then read.
void Learner::gather_minibatch(int mb) {
  const int M = cfg_.minibatch_size();
  mb_index_ = mb;
  for (int j = 0; j < M; ++j) {
    const auto k = static_cast<std::ptrdiff_t>(perm_[sz(static_cast<long long>(mb) * M + j)]);
    mb_logprob_[sz(j)] = logprob_[sz(k)];
    mb_advantages_[sz(j)] = advantages_[sz(k)];
    mb_returns_[sz(j)] = returns_[sz(k)];
    mb_old_values_[sz(j)] = values_[sz(k)];
    if (cfg_.uses_cost()) {
      mb_cost_advantages_[sz(j)] = cost_advantages_[sz(k)];
      mb_cost_returns_[sz(j)] = cost_returns_[sz(k)];
      mb_old_cost_values_[sz(j)] = cost_values_[sz(k)];
    }
  }
}

// Observations and actions of minibatch columns [first, first + count).
void Learner::gather_columns(int first, int count) {
  const int M = cfg_.minibatch_size();
  for (int j = first; j < first + count; ++j) {
    const auto k =
        static_cast<std::ptrdiff_t>(perm_[sz(static_cast<long long>(mb_index_) * M + j)]);
    const auto col = static_cast<std::ptrdiff_t>(j);
    std::copy_n(obs_normalized_.data() + k * obs_dim_, obs_dim_, mb_obs_.data() + col * obs_dim_);
    std::copy_n(act_unclipped_.data() + k * act_dim_, act_dim_, mb_act_.data() + col * act_dim_);
  }
}

// Per minibatch, as CleanRL, over the minibatches of all ranks together (losses.cpp's
// standardize, its sums taken over the ranks); LPPO then folds in the cost advantage with the
// multiplier.
void Learner::normalize_advantages(double lambda) {
  const int M = cfg_.minibatch_size();
  const bool reward = cfg_.norm_adv, cost = cfg_.uses_cost();
  if (!reward && !cost) return;
  float* x[2] = {mb_advantages_.data(), mb_cost_advantages_.data()};
  const bool on[2] = {reward, cost};
  const bool scale[2] = {true, cfg_.norm_cost_adv};
  const double n = static_cast<double>(M) * comm_->size();
  double mean[2] = {0, 0}, var[2] = {0, 0};
  for (int k = 0; k < 2; ++k)
    if (on[k])
      for (int b = 0; b < M; ++b) mean[k] += static_cast<double>(x[k][b]);
  comm_->sum(mean, 2);
  for (double& m : mean) m /= n;
  for (int k = 0; k < 2; ++k)
    if (on[k])
      for (int b = 0; b < M; ++b) {
        const double d = static_cast<double>(x[k][b]) - mean[k];
        var[k] += d * d;
      }
  comm_->sum(var, 2);
  for (int k = 0; k < 2; ++k) {
    if (!on[k]) continue;
    // Unbiased std, as torch's .std() in CleanRL.
    const double sd = n > 1 ? std::sqrt(var[k] / (n - 1)) : 0.0;
    const double inv = scale[k] ? 1.0 / (sd + 1e-8) : 1.0;
    for (int b = 0; b < M; ++b)
      x[k][b] = static_cast<float>((static_cast<double>(x[k][b]) - mean[k]) * inv);
  }
  if (cost)
    penalized_advantage(mb_advantages_.data(), mb_cost_advantages_.data(), M, lambda,
                        mb_advantages_.data());
}

// Forward of the three networks on both halves, the losses on the whole minibatch, backward on
// both halves, then each network's gradient is the sum of its halves (averaged over the ranks by
// this, the calling thread: only it talks to the other ranks), clipped, and stepped.
PolicyLossStats Learner::train_minibatch(double lr) {
  const int M = cfg_.minibatch_size();
  mb_learning_rate_ = lr;
  parallel(Phase::kForward);
  float dlog_std[kMaxPolicyLossActions];
  assert(act_dim_ <= kMaxPolicyLossActions);
  PolicyLossStats ps = ppo_policy_loss(
      mb_mean_.data(), policy.log_std(), mb_act_.data(), mb_logprob_.data(), mb_advantages_.data(),
      act_dim_, M, cfg_.clip_coef, cfg_.ent_coef, mb_grad_mean_.data(), dlog_std);
  mb_value_loss_ = value_loss(mb_value_.data(), mb_old_values_.data(), mb_returns_.data(), M,
                              cfg_.clip_vloss, cfg_.clip_coef, mb_grad_value_.data());
  mb_cost_loss_ = cfg_.uses_cost() ? value_loss(mb_cost_value_.data(), mb_old_cost_values_.data(),
                                                mb_cost_returns_.data(), M, cfg_.clip_vloss,
                                                cfg_.clip_coef, mb_grad_cost_value_.data())
                                   : 0.0;
  parallel(Phase::kBackward);
  float* ls_grad = policy.net.extra_grads().data();  // the MLP's backward leaves log-std alone
  for (int k = 0; k < act_dim_; ++k) ls_grad[k] += dlog_std[k];
  parallel(Phase::kReduce);
  if (comm_->size() > 1) {
    for (int i = 0; i < active_nets(); ++i)
      comm_->average(net(i).grads().data(), net(i).grads().size());
    comm_->sum(&ps.approx_kl, 1);  // all ranks stop on the same (global mean) KL
    ps.approx_kl /= comm_->size();
    parallel(Phase::kNorm);
  }
  for (int i = 0; i < active_nets(); ++i) {
    // The norm clip on the norm summed from the two ranges, applied inside the Adam step.
    Halves& h = halves_[i];
    const double n = std::sqrt(h.norm_sq[0] + h.norm_sq[1]);
    h.grad_scale = static_cast<float>(clip_scale(n, cfg_.max_grad_norm));
    opt(i).begin_step();
  }
  parallel(Phase::kStep);
  // A projection after the step, so both update_threads settings see the same bytes.
  float* ls = policy.net.extra().data();
  for (int k = 0; k < act_dim_; ++k)
    ls[k] = std::clamp(ls[k], static_cast<float>(cfg_.log_std_min),
                       static_cast<float>(cfg_.log_std_max));
  return ps;
}

void Learner::parallel(Phase p) {
  HelperThread* helper = helper_.get();
  assert((helper != nullptr) == (cfg_.update_threads == 2));
  if (helper == nullptr) {
    run_phase(p, 0);
    run_phase(p, 1);
    return;
  }
  phase_ = p;
  helper->start(&Learner::phase_job, this);
  run_phase(p, 0);
  helper->wait();
}

// Part `part` of a phase: a half of the minibatch (forward, backward) or of each network's
// parameters (reduce, norm, step). Parts touch disjoint memory.
void Learner::run_phase(Phase p, int part) {
  const int M = cfg_.minibatch_size();
  const int first = part == 0 ? 0 : M / 2, count = part == 0 ? M / 2 : M - M / 2;
  if (p == Phase::kForward) gather_columns(first, count);
  float* outs[3] = {mb_mean_.data(), mb_value_.data(), mb_cost_value_.data()};
  const float* dys[3] = {mb_grad_mean_.data(), mb_grad_value_.data(), mb_grad_cost_value_.data()};
  for (int i = 0; i < active_nets(); ++i) {
    Mlp<float>& m = net(i);
    Halves& h = halves_[i];
    const std::span<float> g0 = m.grads();
    const std::size_t P = g0.size(), lo = part == 0 ? 0 : P / 2, hi = part == 0 ? P / 2 : P;
    const int out = m.out_dim();
    switch (p) {
      case Phase::kForward: {
        if (count == 0) break;
        const auto y = m.forward(
            h.ws[part], mb_obs_.data() + static_cast<std::ptrdiff_t>(first) * obs_dim_, count);
        std::copy(y.data(), y.data() + y.size(),
                  outs[i] + static_cast<std::ptrdiff_t>(first) * out);
        break;
      }
      case Phase::kBackward: {
        const std::span<float> g = part == 0 ? g0 : std::span<float>(h.grads1);
        std::fill(g.begin(), g.end(), 0.f);
        if (count > 0) m.backward(h.ws[part], dys[i] + static_cast<std::ptrdiff_t>(first) * out, g);
        break;
      }
      case Phase::kReduce:
      case Phase::kNorm: {
        double s = 0;
        for (std::size_t k = lo; k < hi; ++k) {
          if (p == Phase::kReduce) g0[k] += h.grads1[k];
          s += static_cast<double>(g0[k]) * static_cast<double>(g0[k]);
        }
        h.norm_sq[part] = s;
        break;
      }
      case Phase::kStep:
        opt(i).update(m.params(), g0, mb_learning_rate_, lo, hi, h.grad_scale);
        break;
    }
  }
}

// The rollout is trained: the next one starts empty, on the next iteration's RNG stream.
void Learner::start_next_rollout() {
  std::fill(steps_recorded_.begin(), steps_recorded_.end(), 0);
  std::fill(bootstrapped_.begin(), bootstrapped_.end(), 0);
  std::fill(noise_fresh_.begin(), noise_fresh_.end(), 1);
  ++iteration_;
  seed_rng();
}

}  // namespace navenv::agent
