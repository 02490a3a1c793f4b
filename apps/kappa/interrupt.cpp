// Async-signal-safe interrupt handlers: the handler stores to lock-free atomics only.
#include "interrupt.h"

#include <csignal>

namespace kappa::cli {

namespace {

static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free int");

std::atomic<bool> g_interrupted{false};
std::atomic<int> g_signal{0};
std::atomic<bool> g_installed{false};

extern "C" void on_signal(int sig) {
  g_signal.store(sig, std::memory_order_relaxed);
  g_interrupted.store(true, std::memory_order_relaxed);
}

}  // namespace

const std::atomic<bool>* install_interrupt_handlers() {
  if (!g_installed.exchange(true)) {
    struct sigaction sa = {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND | SA_RESTART;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
  }
  return &g_interrupted;
}

int interrupt_signal() { return g_signal.load(std::memory_order_relaxed); }

}  // namespace kappa::cli
