#include "core/distributed.h"

#include <csignal>

// Debian's LibTorch is built with Gloo, but its headers only declare
// ProcessGroupGloo under this macro (libgloo-dev provides gloo's headers).
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO 1
#endif
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/torch.h>

#include <chrono>
#include <cstdlib>
#include <mutex>
#include <stdexcept>

namespace mvrl {

namespace {

const char* env_or_null(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : nullptr;
}

int64_t env_int(const char* name, int64_t def, int64_t lo, int64_t hi) {
  const char* v = env_or_null(name);
  if (v == nullptr) return def;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v, &end, 10);
  if (errno != 0 || end == v || *end != '\0' || x < lo || x > hi)
    throw std::invalid_argument(std::string(name) + "=" + v + ": expected an integer in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "]");
  return x;
}

bool is_loopback(const std::string& host) { return host == "localhost" || host.rfind("127.", 0) == 0; }

}  // namespace

DistributedOptions distributed_options_from_env() {
  DistributedOptions o;
  o.world_size = static_cast<int>(env_int("WORLD_SIZE", 1, 1, 1 << 20));
  if (o.world_size == 1) return o;
  if (env_or_null("RANK") == nullptr)
    throw std::invalid_argument("WORLD_SIZE=" + std::to_string(o.world_size) + " but RANK is not set (set RANK, 0 to " +
                                std::to_string(o.world_size - 1) + ", for each process, as torchrun does)");
  o.rank = static_cast<int>(env_int("RANK", 0, 0, o.world_size - 1));
  o.local_rank = static_cast<int>(env_int("LOCAL_RANK", o.rank, 0, o.world_size - 1));
  if (const char* a = env_or_null("MASTER_ADDR")) o.master_addr = a;
  o.master_port = static_cast<int>(env_int("MASTER_PORT", o.master_port, 1, 65535));
  if (const char* t = env_or_null("MVRL_DIST_TIMEOUT_S")) {
    char* end = nullptr;
    o.timeout_s = std::strtod(t, &end);
    if (end == t || *end != '\0' || !(o.timeout_s > 0) || o.timeout_s > 86400)
      throw std::invalid_argument(std::string("MVRL_DIST_TIMEOUT_S=") + t + ": expected seconds in (0, 86400]");
  }
  return o;
}

struct DataParallelGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

DataParallelGroup::DataParallelGroup(DistributedOptions options)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {}

DataParallelGroup::~DataParallelGroup() = default;

std::shared_ptr<DataParallelGroup> DataParallelGroup::connect(const DistributedOptions& o) {
  if (o.world_size < 1 || o.rank < 0 || o.rank >= o.world_size)
    throw std::invalid_argument("data-parallel group: rank " + std::to_string(o.rank) + " of world size " +
                                std::to_string(o.world_size));
  // A peer that went away must end this rank with an error naming the
  // operation, not silently: gloo writes to its sockets with writev(), which
  // raises SIGPIPE (default action: death, exit status 141) once the peer's
  // end is closed. Ignored, the write fails with EPIPE and gloo throws.
  // (The setting stays for the process and its children, e.g. gnuplot,
  // which then see EPIPE rather than dying on a closed pipe.)
  if (o.world_size > 1) std::signal(SIGPIPE, SIG_IGN);
  std::shared_ptr<DataParallelGroup> g(new DataParallelGroup(o));
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(o.timeout_s * 1000));
  const std::string where = o.master_addr + ":" + std::to_string(o.master_port);
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(o.master_port);
    so.isServer = o.rank == 0;
    so.numWorkers = static_cast<std::size_t>(o.world_size);
    so.waitWorkers = true;
    so.timeout = timeout;
    g->impl_->store = c10::make_intrusive<c10d::TCPStore>(o.master_addr, so);
    auto opts = c10d::ProcessGroupGloo::Options::create(timeout);
    if (const char* ifname = env_or_null("GLOO_SOCKET_IFNAME"))
      opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    else if (is_loopback(o.master_addr))
      opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    else
      opts->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    g->impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(g->impl_->store, o.rank, o.world_size, opts);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (const size_t nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    throw DistributedError("rank " + std::to_string(o.rank) + " of " + std::to_string(o.world_size) +
                           ": rendezvous at " + where + " failed within " + std::to_string(o.timeout_s) +
                           " s (MVRL_DIST_TIMEOUT_S): " + msg + " (did every rank start, with the same MASTER_ADDR, "
                           "MASTER_PORT and WORLD_SIZE?)");
  }
  return g;
}

namespace {

template <class F>
void guarded(const DataParallelGroup& g, const char* op, const char* what, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (const size_t nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    throw DistributedError("rank " + std::to_string(g.rank()) + " of " + std::to_string(g.world_size()) + ": " + op +
                           " of " + what + " failed: " + msg + " (a peer died, or did not reach this point within " +
                           std::to_string(static_cast<int64_t>(g.options().timeout_s)) + " s: MVRL_DIST_TIMEOUT_S)");
  }
}

}  // namespace

void DataParallelGroup::all_reduce_sum(at::Tensor& t, const char* what) {
  if (world_size() == 1) return;
  guarded(*this, "all-reduce", what, [&] {
    std::vector<at::Tensor> ts{t};
    impl_->group->allreduce(ts)->wait();
  });
}

void DataParallelGroup::all_reduce_mean(at::Tensor& t, const char* what) {
  all_reduce_sum(t, what);
  if (world_size() > 1) t.div_(static_cast<double>(world_size()));
}

void DataParallelGroup::broadcast(at::Tensor& t, int root, const char* what) {
  if (world_size() == 1) return;
  guarded(*this, "broadcast", what, [&] {
    std::vector<at::Tensor> ts{t};
    c10d::BroadcastOptions bo;
    bo.rootRank = root;
    impl_->group->broadcast(ts, bo)->wait();
  });
}

double DataParallelGroup::sum(double value, const char* what) {
  at::Tensor t = torch::full({1}, value, torch::kFloat64);
  all_reduce_sum(t, what);
  return t.item<double>();
}

bool DataParallelGroup::any(bool value, const char* what) { return sum(value ? 1.0 : 0.0, what) > 0; }

double DataParallelGroup::from_main(double value, const char* what) {
  at::Tensor t = torch::full({1}, value, torch::kFloat64);
  broadcast(t, 0, what);
  return t.item<double>();
}

void DataParallelGroup::barrier(const char* what) { (void)sum(0.0, what); }

namespace {
std::mutex g_mutex;
std::shared_ptr<DataParallelGroup> g_group;
}  // namespace

std::shared_ptr<DataParallelGroup> data_parallel_group() {
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_group;
}

void set_data_parallel_group(std::shared_ptr<DataParallelGroup> group) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_group = std::move(group);
}

}  // namespace mvrl
