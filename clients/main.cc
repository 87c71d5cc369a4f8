// tensegrity: the command-line client (DESIGN.md §13). Local verbs simulate without a daemon (eval,
// trajectory, optimize, bench); the others talk to a tensegrityd at --url.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "server/client.h"
#include "server/job.h"
#include "server/spec.h"
#include "sim/condition.h"
#include "sim/evaluate.h"
#include "sim/policy.h"
#include "sim/robot.h"

#ifdef TENSEGRITY_HAVE_BENCH
#include "tests/bench/bench.h"
#endif

namespace {

constexpr int kUsageError = 2;

// A usage or input error: printed as "tensegrity: <message>", exit code 2.
struct UsageError {
  std::string message;
};

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError{"cannot read '" + path + "'"};
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

nlohmann::json ParseJsonText(const std::string& text, const std::string& what) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw UsageError{what + " is not valid JSON"};
  return j;
}

// A flag value that is JSON, or a bare string (condition shorthands such as noise:0.1).
nlohmann::json JsonOrString(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  return j.is_discarded() ? nlohmann::json(text) : j;
}

template <class T>
T OrUsage(sim::Result<T> result, const std::string& what) {
  if (!result) {
    const auto& e = result.error();
    throw UsageError{what + ": " + (e.field.empty() ? "" : e.field + ": ") + e.message};
  }
  return std::move(result).value();
}

// ---- local simulation -----------------------------------------------------------------------------

struct LocalFlags {
  std::string policy_path;
  std::string condition;
  std::string episode;
  std::string robot;
  uint64_t seed = 0;
  double fps = 30.0;
};

void AddLocalFlags(CLI::App& command, LocalFlags& flags, bool with_fps) {
  command.add_option("--policy", flags.policy_path, "policy JSON file (cables and/or genome)")->required();
  command.add_option("--condition", flags.condition, "condition JSON or shorthand (default: the policy's)");
  command.add_option("--episode", flags.episode, "episode JSON (default: the policy's, else DESIGN.md §6)");
  command.add_option("--robot", flags.robot, "robot JSON (default: the policy's, else DESIGN.md §4)");
  command.add_option("--seed", flags.seed, "evaluation seed (noise and start jitter)");
  if (with_fps) command.add_option("--fps", flags.fps, "frames per second")->check(CLI::Range(1.0, 1000.0));
}

// The robot, condition, episode and policy of a local run: flags first, then the policy file's own
// blocks, then the defaults.
struct LocalRun {
  sim::RobotSpec robot;
  sim::Condition condition;
  sim::Episode episode;
  sim::Policy policy;
};

LocalRun LoadLocalRun(const LocalFlags& flags) {
  const nlohmann::json file = ParseJsonText(ReadFile(flags.policy_path), "--policy " + flags.policy_path);
  if (!file.is_object()) throw UsageError{"--policy " + flags.policy_path + ": must hold a JSON object"};
  auto block = [&](const std::string& flag_value, const std::string& key, const std::string& flag) {
    if (!flag_value.empty()) return std::make_pair(JsonOrString(flag_value), flag);
    if (file.contains(key) && !file.at(key).is_null()) return std::make_pair(file.at(key), flags.policy_path);
    return std::make_pair(nlohmann::json::object(), std::string("default"));
  };
  LocalRun run;
  auto [robot_json, robot_from] = block(flags.robot, "robot", "--robot");
  run.robot = OrUsage(sim::RobotFromJson(robot_json), robot_from);
  auto [condition_json, condition_from] = block(flags.condition, "condition", "--condition");
  run.condition = OrUsage(sim::ConditionFromJson(condition_json), condition_from);
  auto [episode_json, episode_from] = block(flags.episode, "episode", "--episode");
  run.episode = OrUsage(sim::EpisodeFromJson(episode_json), episode_from);
  nlohmann::json signals = nlohmann::json::object();
  if (file.contains("cables")) signals["cables"] = file.at("cables");
  if (file.contains("genome")) signals["genome"] = file.at("genome");
  if (signals.empty()) throw UsageError{"--policy " + flags.policy_path + ": needs \"cables\" or \"genome\""};
  run.policy = OrUsage(sim::PolicyFromJson(signals, run.robot), "--policy " + flags.policy_path);
  return run;
}

int RunEval(const LocalFlags& flags) {
  const LocalRun run = LoadLocalRun(flags);
  sim::SettledCache cache;
  const sim::Evaluation evaluation =
      sim::Evaluate(run.robot, run.condition, run.episode, run.policy, flags.seed, &cache);
  std::cout << sim::ToJson(evaluation, run.condition, run.episode).dump(2) << "\n";
  return 0;
}

int RunTrajectory(const LocalFlags& flags) {
  const LocalRun run = LoadLocalRun(flags);
  const sim::Trajectory trajectory =
      sim::RecordTrajectory(run.robot, run.condition, run.episode, run.policy, flags.seed, flags.fps);
  std::cout << sim::ToJson(trajectory).dump() << "\n";
  return 0;
}

// ---- progress bar ---------------------------------------------------------------------------------

// One line on stderr, redrawn in place: generation, evaluations, best, eta.
void DrawProgress(int64_t generation, std::optional<int64_t> generations, int64_t evaluations,
                  std::optional<double> best_m, std::optional<double> eta_s) {
  constexpr int kWidth = 24;
  std::string bar;
  if (generations && *generations > 0) {
    const int filled =
        static_cast<int>(kWidth * std::min<double>(1.0, double(generation) / double(*generations)));
    bar = "[" + std::string(filled, '#') + std::string(kWidth - filled, ' ') + "] ";
  }
  std::fprintf(stderr, "\r%sgeneration %lld%s  evaluations %lld  best %s m  eta %s   ", bar.c_str(),
               static_cast<long long>(generation),
               generations ? ("/" + std::to_string(*generations)).c_str() : "",
               static_cast<long long>(evaluations), best_m ? std::to_string(*best_m).c_str() : "-",
               eta_s ? (std::to_string(static_cast<int64_t>(std::lround(*eta_s))) + " s").c_str() : "-");
  std::fflush(stderr);
}

// ---- optimize -------------------------------------------------------------------------------------

int RunOptimize(const std::string& spec_path, int threads, bool quiet) {
  const nlohmann::json spec_json = ParseJsonText(ReadFile(spec_path), "--spec " + spec_path);
  auto spec = server::ParseJobSpec(spec_json);
  if (!spec) {
    std::string message = "--spec " + spec_path + ": invalid job spec";
    for (const auto& e : spec.error().errors) message += "\n  " + e.field + ": " + e.message;
    if (spec.error().errors.empty()) message += ": " + spec.error().detail;
    throw UsageError{message};
  }
  const std::optional<int64_t> generations =
      spec->budget.contains("generations")
          ? std::optional<int64_t>(spec->budget.at("generations").get<int64_t>())
          : std::nullopt;
  auto result = server::RunJobLocally(*spec, threads, [&](const server::LocalProgress& p) {
    if (!quiet) DrawProgress(p.generation, generations, p.evaluations, p.best_so_far_m, p.eta_s);
  });
  if (!quiet) std::fprintf(stderr, "\n");
  if (!result) {
    std::cerr << "tensegrity: optimize failed: " << result.error().detail << "\n";
    return 1;
  }
  std::cout << result->dump(2) << "\n";
  return 0;
}

// ---- client verbs ---------------------------------------------------------------------------------

struct ClientFlags {
  std::string url = "http://127.0.0.1:8080";
  std::string token_file;
};

std::string Token(const ClientFlags& flags) {
  if (flags.token_file.empty()) return "";
  std::string token = ReadFile(flags.token_file);
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  return token;
}

// Prints a reply: the body on stdout for 2xx (exit 0), the problem's detail and fields on stderr
// otherwise (exit 1).
int PrintReply(const server::ClientResponse& response) {
  if (!response.ok) {
    std::cerr << "tensegrity: no answer: " << response.error << "\n";
    return 1;
  }
  if (response.status >= 200 && response.status < 300) {
    nlohmann::json body = nlohmann::json::parse(response.body, nullptr, false);
    std::cout << (body.is_discarded() ? response.body : body.dump(2)) << "\n";
    return 0;
  }
  nlohmann::json problem = nlohmann::json::parse(response.body, nullptr, false);
  std::cerr << "tensegrity: HTTP " << response.status;
  if (!problem.is_discarded() && problem.is_object()) {
    std::cerr << ": " << problem.value("detail", "");
    for (const auto& e : problem.value("errors", nlohmann::json::array())) {
      std::cerr << "\n  " << e.value("field", "") << ": " << e.value("message", "");
    }
  }
  std::cerr << "\n";
  return 1;
}

int RunWait(server::ApiClient& client, const std::string& id, bool quiet) {
  const std::string path = "/v1/jobs/" + id;
  for (;;) {
    auto response = client.Get(path);
    if (!response.ok || response.status != 200) return PrintReply(response);
    const nlohmann::json job = nlohmann::json::parse(response.body);
    const std::string state = job.value("state", "");
    const nlohmann::json& progress = job.at("progress");
    std::optional<int64_t> generations;
    const auto& budget = job.at("spec").value("budget", nlohmann::json::object());
    if (budget.contains("generations")) generations = budget.at("generations").get<int64_t>();
    auto number = [&](const char* key) {
      return progress.contains(key) && progress.at(key).is_number()
                 ? std::optional<double>(progress.at(key).get<double>())
                 : std::nullopt;
    };
    if (!quiet) {
      DrawProgress(progress.value("generation", int64_t{0}), generations,
                   progress.value("evaluations", int64_t{0}), number("best_fitness_m"), number("eta_s"));
    }
    if (state == "completed" || state == "failed" || state == "cancelled") {
      if (!quiet) std::fprintf(stderr, "\n");
      std::cout << job.dump(2) << "\n";
      return state == "completed" ? 0 : 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tensegrity: simulate, optimise and manage tensegrity gaits"};
  app.require_subcommand(1);

  LocalFlags eval_flags;
  CLI::App* eval = app.add_subcommand("eval", "simulate a policy locally and print its evaluation");
  AddLocalFlags(*eval, eval_flags, false);
  LocalFlags trajectory_flags;
  CLI::App* trajectory = app.add_subcommand("trajectory", "print the frames of a policy's episode");
  AddLocalFlags(*trajectory, trajectory_flags, true);

  std::string spec_path;
  int threads = 0;
  bool quiet = false;
  CLI::App* optimize = app.add_subcommand("optimize", "run a job locally in the foreground");
  optimize->add_option("--spec", spec_path, "job spec JSON file")->required();
  optimize->add_option("--threads", threads, "evaluation threads (0: all cores)")->check(CLI::Range(0, 4096));
  optimize->add_flag("--quiet", quiet, "no progress bar");

  CLI::App* bench = app.add_subcommand("bench", "run the benchmarks");
  bench->allow_extras();
  bench->prefix_command();

  // Client verbs against a daemon.
  ClientFlags client_flags;
  std::string id;
  std::string status_filter;
  std::string job_filter;
  int64_t limit = 50;
  auto add_client = [&](const std::string& name, const std::string& help, bool with_id) {
    CLI::App* command = app.add_subcommand(name, help);
    command->add_option("--url", client_flags.url, "daemon URL")->capture_default_str();
    command->add_option("--token-file", client_flags.token_file, "bearer token file")
        ->check(CLI::ExistingFile);
    if (with_id) command->add_option("id", id, "job id")->required();
    command->add_flag("--quiet", quiet, "no progress bar");
    return command;
  };
  CLI::App* submit = add_client("submit", "submit a job spec", false);
  submit->add_option("--spec", spec_path, "job spec JSON file")->required();
  CLI::App* status = add_client("status", "show a job", true);
  CLI::App* wait = add_client("wait", "wait for a job to end, with a progress bar", true);
  CLI::App* jobs = add_client("jobs", "list jobs", false);
  jobs->add_option("--status", status_filter, "only jobs in these states (comma-separated)");
  jobs->add_option("--limit", limit, "page size")->check(CLI::Range(1, 1000));
  CLI::App* best = add_client("best", "show a job's best policy", true);
  CLI::App* policies = add_client("policies", "list policies", false);
  policies->add_option("--job", job_filter, "only the policy of this job");
  policies->add_option("--limit", limit, "page size")->check(CLI::Range(1, 1000));
  CLI::App* pause = add_client("pause", "pause a job", true);
  CLI::App* resume = add_client("resume", "resume a paused job", true);
  CLI::App* cancel = add_client("cancel", "cancel a job", true);
  std::string backup_file;
  CLI::App* backup =
      add_client("backup", "write a consistent copy of the daemon's database to a new .db file", false);
  backup->add_option("file", backup_file, "the new file, on the daemon's machine (made absolute here)")
      ->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kUsageError;
  }

  try {
    if (*eval) return RunEval(eval_flags);
    if (*trajectory) return RunTrajectory(trajectory_flags);
    if (*optimize) return RunOptimize(spec_path, threads, quiet);
    if (*bench) {
#ifdef TENSEGRITY_HAVE_BENCH
      std::vector<std::string> rest = bench->remaining();
      std::vector<char*> args = {argv[0]};
      for (auto& a : rest) args.push_back(a.data());
      return bench::RunBench(static_cast<int>(args.size()), args.data());
#else
      throw UsageError{"bench: this build has no benchmarks (tests/bench not built)"};
#endif
    }

    server::ApiClient client(client_flags.url, Token(client_flags));
    if (*submit) {
      const nlohmann::json spec = ParseJsonText(ReadFile(spec_path), "--spec " + spec_path);
      return PrintReply(client.Post("/v1/jobs", spec.dump()));
    }
    if (*status) return PrintReply(client.Get("/v1/jobs/" + id));
    if (*wait) return RunWait(client, id, quiet);
    if (*jobs) {
      std::string path = "/v1/jobs?limit=" + std::to_string(limit);
      if (!status_filter.empty()) path += "&status=" + status_filter;
      return PrintReply(client.Get(path));
    }
    if (*best) return PrintReply(client.Get("/v1/jobs/" + id + "/best"));
    if (*policies) {
      std::string path = "/v1/policies?limit=" + std::to_string(limit);
      if (!job_filter.empty()) path += "&job_id=" + job_filter;
      return PrintReply(client.Get(path));
    }
    if (*pause) return PrintReply(client.Post("/v1/jobs/" + id + "/pause", "{}"));
    if (*resume) return PrintReply(client.Post("/v1/jobs/" + id + "/resume", "{}"));
    if (*cancel) return PrintReply(client.Post("/v1/jobs/" + id + "/cancel", "{}"));
    if (*backup) {
      // The daemon wants an absolute path; a relative one is taken from this shell's folder.
      const std::string path = std::filesystem::absolute(backup_file).lexically_normal().string();
      return PrintReply(client.Post(
          "/v1/backup",
          nlohmann::json{{"path", path}}.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)));
    }
  } catch (const UsageError& e) {
    std::cerr << "tensegrity: " << e.message << "\n";
    return kUsageError;
  }
  return kUsageError;
}
