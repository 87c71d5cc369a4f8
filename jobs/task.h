// Evaluation tasks (docs/mpi.md): every evaluation the daemon runs is a pure function of a serialisable
// task, (set-up, genome, seed) -> sim::Evaluation, so that it can run on any rank of an MPI job with a
// result bit-identical to the one this process would compute. The set-up (robot, condition, episode, and
// how a genome becomes a policy) travels once per rank, named by a key; only genomes, seeds and results
// travel per evaluation. This header has no MPI in it: the messages' wire form, their decoder (refusing
// bad input) and the interface of a remote evaluator, implemented over MPI by server/mpi.h.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "base/task.h"
#include "sim/condition.h"
#include "sim/error.h"
#include "sim/evaluate.h"
#include "sim/policy.h"
#include "sim/robot.h"

namespace jobs {

// What an evaluation depends on besides the genome and the seed.
struct TaskSetup {
  sim::RobotSpec robot;
  sim::Condition condition;
  sim::Episode episode;
  // Evaluation jobs: the policy evaluated, as stored ({"cables", "genome"}; it travels as this JSON, which
  // PolicyFromJson reads bit for bit), and parsed; the task's genome is then empty. Optimisation jobs:
  // null and none, the genome becomes the policy (the hand-coded controller's 2 genes when
  // `reduced_genome`).
  nlohmann::json policy_json;
  std::optional<sim::Policy> policy;
  bool reduced_genome = false;
  sim::PolicyKind kind = sim::PolicyKind::kSinusoid;  // the family a genome encodes (optimisation jobs)
  // What the episodes' fitness measures: each episode's goal is sim::DrawGoal(task, seed).
  base::Task task;
};

// The set-up of an evaluation job's episodes under `condition`: its policy parsed from `policy_json`.
// Errors: the policy is invalid (the field named).
base::Result<TaskSetup> PolicySetup(const sim::RobotSpec& robot, const sim::Condition& condition,
                                    const sim::Episode& episode, const nlohmann::json& policy_json);
// Why `genome` cannot run under `setup` (a fixed policy takes no genome; else the genome has the
// controller's size), or nothing.
std::optional<std::string> TaskGenomeError(const TaskSetup& setup, std::span<const double> genome);
// The policy of `genome` under `setup` (its fixed policy when it has one). Precondition: no
// TaskGenomeError.
sim::Policy TaskPolicy(const TaskSetup& setup, std::span<const double> genome);
// Runs the task: sim::Evaluate of TaskPolicy(setup, genome) seeded `seed`, toward the goal
// sim::DrawGoal(setup.task, seed). Thread safety: constant.
// Precondition: no TaskGenomeError.
sim::Evaluation RunTask(const TaskSetup& setup, std::span<const double> genome, uint64_t seed,
                        sim::SettledCache* cache, std::stop_token stop);

// A set-up in its wire form: its JSON text ({"robot", "condition", "episode", "task", "policy" |
// "reduced_genome" with "policy_kind"}; a text without "task" reads as the distance task)
// and the key that names it (FNV-1a 64 of the text).
struct EncodedSetup {
  std::string text;
  uint64_t key = 0;
};
EncodedSetup EncodeSetup(const TaskSetup& setup);
// Reads a set-up's text back (the same objects as the ones encoded). Errors name the bad field.
base::Result<TaskSetup> DecodeSetup(std::string_view text);

// ---- messages between rank 0 and the evaluator ranks ---------------------------------------------

// Evaluator -> rank 0, once at start: how many evaluations the rank runs at once.
struct HelloMessage {
  int32_t threads = 1;
};
// Rank 0 -> evaluator: one evaluation. `setup` is empty when the rank already holds the set-up `key`;
// `reset` tells it to forget every set-up held before this one (rank 0 bounds what each rank holds).
struct TaskMessage {
  uint64_t id = 0;
  uint64_t key = 0;
  bool reset = false;
  std::string setup;
  std::vector<double> genome;
  uint64_t seed = 0;
};
// Rank 0 -> evaluator: the caller stopped waiting for task `id` (its batch was cancelled): stop it.
struct CancelMessage {
  uint64_t id = 0;
};
enum class TaskStatus : uint8_t {
  kOk = 0,       // `evaluation` holds the result
  kStopped = 1,  // the task was cancelled before it ended (nothing of it is kept)
  kFailed = 2,   // the task could not run (`error` says why)
};
// Evaluator -> rank 0: the outcome of task `id`, with its wall time on the evaluator.
struct ResultMessage {
  uint64_t id = 0;
  TaskStatus status = TaskStatus::kOk;
  sim::Evaluation evaluation;
  double seconds = 0.0;
  std::string error;
};
// Rank 0 -> evaluator: leave (the daemon is stopping).
struct StopMessage {};
// Rank 0 -> evaluator: are you there (the MPI watchdog asks a rank it has not heard from for a quarter of
// its time); evaluator -> rank 0: here I am, sent by the rank's communicator thread, which answers
// whatever its evaluations are doing.
struct PingMessage {};

using Message =
    std::variant<HelloMessage, TaskMessage, CancelMessage, ResultMessage, StopMessage, PingMessage>;

// The bytes of a message: a type byte, then its fields (integers little-endian, doubles by their bits,
// strings and arrays with a 32-bit length), so that every number arrives bit for bit.
std::string EncodeMessage(const Message& message);
// Reads a message. Refused (nullopt): an unknown type, a truncated or overlong message, a length past the
// message's end or past the limits (a set-up or error of at most kMaxMessageText bytes, a genome of at
// most kMaxMessageGenes genes), a boolean other than 0 or 1, an unknown status.
std::optional<Message> DecodeMessage(std::string_view bytes);
inline constexpr size_t kMaxMessageText = size_t{16} << 20;
inline constexpr size_t kMaxMessageGenes = size_t{1} << 16;

// ---- the remote evaluator ------------------------------------------------------------------------

// What a task produced on the rank that ran it.
struct TaskOutcome {
  TaskStatus status = TaskStatus::kOk;
  sim::Evaluation evaluation;
  double seconds = 0.0;  // wall time of the evaluation on its rank
  int rank = 0;
  std::string error;
};

// An evaluator rank the watchdog finds silent: it has answered nothing (no result, no reply to a ping)
// for `silent_s` seconds, at least the watchdog's time.
struct SilentRank {
  int rank = 0;
  double silent_s = 0.0;
};

// What a remote evaluator's watchdog tells its watcher (the runner). Both are called on the evaluator's
// communicator thread: they must return quickly, and never call the evaluator.
struct WatchHandlers {
  // `rank` went silent. `waiting` holds the stop tokens given to Run by the callers now waiting for a task
  // that rank holds (or, while every evaluator rank is silent, for a queued task): their work cannot end
  // unless they are stopped. Called once per rank going silent, and again for tasks queued later while
  // no rank answers.
  std::function<void(const SilentRank& rank, const std::vector<std::stop_token>& waiting)> silent;
  // `rank`, silent before, answers again.
  std::function<void(int rank)> answers;
};

// Runs tasks on other processes (the evaluator ranks of an MPI job, server/mpi.h). Thread safety: Run
// may be called from any number of threads at once.
class RemoteEvaluator {
 public:
  virtual ~RemoteEvaluator() = default;
  // ---- the watchdog (docs/mpi.md); an evaluator without one keeps these defaults ----
  // The time after which a rank that answers nothing is silent, in seconds (0: no watchdog).
  virtual double watchdog_s() const { return 0.0; }
  // The ranks silent now, in rank order.
  virtual std::vector<SilentRank> SilentRanks() const { return {}; }
  // Sets the watcher (empty handlers: none). Returns once no call of the previous handlers is running.
  virtual void Watch(WatchHandlers handlers) { (void)handlers; }
  // The processes of the job, this one included (MPI's world size).
  virtual int ranks() const = 0;
  // How many tasks the evaluators run at once, over all of them (the episode pool's width).
  virtual int slots() const = 0;
  // Runs one task on whichever evaluator is free first and waits for its outcome. When `stop` is raised
  // first, returns kStopped at once (the task is taken off the queue, or cancelled where it runs).
  virtual TaskOutcome Run(const EncodedSetup& setup, std::span<const double> genome, uint64_t seed,
                          std::stop_token stop) = 0;
};

}  // namespace jobs
