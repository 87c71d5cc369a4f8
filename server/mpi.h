// tensegrityd under Open MPI (docs/mpi.md): rank 0 is the daemon (API, scheduler, store) and hands every
// evaluation as a task (jobs/task.h) to the evaluator ranks 1..N-1 through one communicator thread, the
// only thread of rank 0 that calls MPI after start-up (MPI_THREAD_SERIALIZED). Without MPI in the build,
// or when not started by mpirun/srun, the process is rank 0 of 1 and nothing here talks to anyone.
#pragma once

#include <memory>

#include "jobs/task.h"

namespace server {

// This process in its MPI job.
struct MpiWorld {
  int rank = 0;
  int size = 1;
  bool initialised = false;  // MPI_Init_thread was called (Finalize must be too)
};

// Whether the build has MPI (TENSEGRITY_MPI and MPI found).
bool MpiBuilt();
// Initialises MPI (MPI_THREAD_SERIALIZED) when the build has it and the process was started by a launcher
// (mpirun, srun: OMPI_COMM_WORLD_SIZE, PMIX_RANK or PMI_RANK in the environment); else rank 0 of 1 with
// MPI untouched, so the daemon runs exactly as without MPI. Errors (the thread level granted is too low)
// are logged and the process exits 1.
MpiWorld InitMpi(int* argc, char*** argv);
// MPI_Finalize, when InitMpi initialised MPI. Call after the communicator is shut down.
void FinalizeMpi(const MpiWorld& world);

// Rank 0 of a world of size > 1: the remote evaluator over MPI, its communicator thread started once
// every evaluator rank has said how many threads it runs. Shutdown() (or the destructor) sends every
// evaluator the stop message and joins the thread; tasks still waiting then end as kStopped.
//
// The watchdog (`watchdog_s` > 0; 0 turns it off): rank 0 pings a rank it has heard nothing from for
// watchdog_s / 4 (the rank's communicator thread answers at once, however long its evaluations run), and
// a rank silent for watchdog_s (a stopped or hung process) is reported: SilentRanks() lists it, it gets
// no more tasks, and the watcher (RemoteEvaluator::Watch, the runner) is given the stop tokens of the
// evaluations waiting for it, until it answers again. At Shutdown, a rank that does not answer the stop
// message within watchdog_s ends the MPI job (MPI_Abort: MPI cannot finalise without it).
class MpiEvaluator : public jobs::RemoteEvaluator {
 public:
  virtual void Shutdown() = 0;
};
std::shared_ptr<MpiEvaluator> StartMpiEvaluator(const MpiWorld& world, double watchdog_s);

// Ranks 1..N-1: run the tasks rank 0 sends on `threads` threads (0 = all cores), each rank with its own
// set-up and settled-state caches, until the stop message. Returns the exit code (0).
int ServeMpiTasks(const MpiWorld& world, int threads);

}  // namespace server
