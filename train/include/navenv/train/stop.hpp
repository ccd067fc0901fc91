#pragma once
/// @file stop.hpp
/// A request to stop training: SIGINT, SIGTERM or SIGUSR1 (which mpirun forwards to every rank;
/// its own Ctrl-C ends the job instead). Training stops after the group steps in flight.
#include <atomic>

namespace navenv::train {

/// Installs the handlers that set the flag of stop_requested().
void install_stop_handlers();
/// True once a handled signal arrived (or request_stop() was called).
bool stop_requested();
/// Sets the flag, as the signals do.
void request_stop();

}  // namespace navenv::train
