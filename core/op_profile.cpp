#include "core/op_profile.h"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <torch/csrc/autograd/profiler_legacy.h>

namespace mvrl {

namespace prof = torch::autograd::profiler;

namespace {

std::string shapes_text(const std::vector<std::vector<int64_t>>& shapes) {
  std::ostringstream s;
  for (size_t i = 0; i < shapes.size(); ++i) {
    s << (i ? " [" : "[");
    for (size_t k = 0; k < shapes[i].size(); ++k) s << (k ? "," : "") << shapes[i][k];
    s << ']';
  }
  return s.str();
}

// A CSV field: quoted when it holds a comma or a quote.
std::string field(const std::string& x) {
  if (x.find_first_of(",\"") == std::string::npos) return x;
  std::string out = "\"";
  for (char c : x) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + '"';
}

}  // namespace

OpProfiler::~OpProfiler() {
  if (!on_) return;
  try {
    prof::disableProfilerLegacy();
  } catch (...) {  // a destructor must not throw; the profile is lost either way
  }
}

void OpProfiler::start() {
  if (on_) throw std::logic_error("OpProfiler::start: already started");
  prof::enableProfilerLegacy(torch::profiler::impl::ProfilerConfig(torch::profiler::impl::ProfilerState::CPU,
                                                                     /*report_input_shapes=*/true,
                                                                     /*profile_memory=*/false, /*with_stack=*/false,
                                                                     /*with_flops=*/true));
  on_ = true;
}

void OpProfiler::stop() {
  if (!on_) return;
  on_ = false;
  prof::thread_event_lists lists = prof::disableProfilerLegacy();
  struct Open {
    prof::LegacyEvent* push;
    double children_us;
  };
  for (auto& events : lists) {
    std::vector<Open> stack;
    for (auto& e : events) {
      if (e.kind() == prof::EventKind::PushRange) {
        stack.push_back({&e, 0.0});
      } else if (e.kind() == prof::EventKind::PopRange) {
        // Pops close the innermost push of the same handle (ranges nest on one thread).
        auto it = std::find_if(stack.rbegin(), stack.rend(),
                               [&](const Open& o) { return o.push->handle() == e.handle(); });
        if (it == stack.rend()) continue;
        const size_t at = static_cast<size_t>(stack.rend() - it) - 1;
        const Open open = stack[at];
        stack.resize(at);
        const double total = open.push->cpuElapsedUs(e);
        OpStat& s = stats_[{open.push->name(), shapes_text(open.push->shapes())}];
        if (s.calls == 0) {
          s.name = open.push->name();
          s.shapes = shapes_text(open.push->shapes());
        }
        ++s.calls;
        s.total_ms += total / 1000.0;
        s.self_ms += std::max(0.0, total - open.children_us) / 1000.0;
        s.gflop += static_cast<double>(open.push->flops()) / 1e9;
        if (!stack.empty()) stack.back().children_us += total;
      }
    }
  }
}

std::vector<OpStat> OpProfiler::table() const {
  std::vector<OpStat> out;
  for (const auto& kv : stats_) out.push_back(kv.second);
  std::sort(out.begin(), out.end(), [](const OpStat& a, const OpStat& b) { return a.self_ms > b.self_ms; });
  return out;
}

double OpProfiler::self_ms() const {
  double t = 0;
  for (const auto& kv : stats_) t += kv.second.self_ms;
  return t;
}

void OpProfiler::write_csv(const std::string& path) const {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  const double all = self_ms();
  out << "name,shapes,calls,self_ms,total_ms,self_share,gflop,gflop_per_s\n";
  for (const auto& s : table())
    out << field(s.name) << ',' << field(s.shapes) << ',' << s.calls << ',' << s.self_ms << ',' << s.total_ms << ','
        << (all > 0 ? s.self_ms / all : 0.0) << ',' << s.gflop << ','
        << (s.gflop > 0 && s.total_ms > 0 ? s.gflop / (s.total_ms / 1000.0) : 0.0) << '\n';
  if (!out.flush()) throw std::runtime_error("cannot write " + path);
}

}  // namespace mvrl
