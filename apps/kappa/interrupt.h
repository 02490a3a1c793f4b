#pragma once
// SIGINT and SIGTERM during a run (interrupt.cpp): the handlers only raise a flag that
// the optimizer reads before every trial step (OptimizerOptions::interrupt); the run then
// ends with the best iterate, which run_job writes before exiting with status 130.
#include <atomic>

namespace kappa::cli {

// Installs the handlers (idempotent) and returns the flag they raise. A second signal
// of the same kind is not caught (SA_RESETHAND): it ends the process at once.
const std::atomic<bool>* install_interrupt_handlers();

// The signal that raised the flag (SIGINT or SIGTERM), 0 if none.
int interrupt_signal();

}  // namespace kappa::cli
