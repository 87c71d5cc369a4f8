// tensegrity: the command-line client (DESIGN.md §13). Local verbs simulate without a daemon (eval,
// trajectory, optimize, bench); the others talk to a tensegrityd at --url.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "base/demand.h"
#include "base/json.h"
#include "base/seeds.h"
#include "base/task.h"
#include "bench/bench.h"
#include "cli_docs.h"
#include "jobs/experiment.h"
#include "jobs/job.h"
#include "jobs/spec.h"
#include "server/client.h"
#include "sim/condition.h"
#include "sim/evaluate.h"
#include "sim/policy.h"
#include "sim/robot.h"
#include "store/records.h"

namespace {

constexpr int kUsageError = 2;

// A usage or input error, a value like every error (base/error.h): printed as "tensegrity: <message>",
// exit code 2 (UsageFailure).
base::Error Usage(std::string message) {
  return base::Error{base::ErrorCode::kInvalidField, "", std::move(message)};
}

// Prints a usage or input error; its exit code.
int UsageFailure(const base::Error& error) {
  std::cerr << "tensegrity: " << error.message << "\n";
  return kUsageError;
}

// The file at `path`, or standard input for "-" (`--spec -`, `--policy -`, `--token-file -`).
base::Result<std::string> ReadFile(const std::string& path) {
  std::stringstream text;
  if (path == "-") {
    text << std::cin.rdbuf();
    if (std::cin.bad()) return Usage("cannot read standard input");
    return text.str();
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Usage("cannot read '" + path + "'");
  text << in.rdbuf();
  return text.str();
}

// A file that exists, or "-" for standard input (CLI::ExistingFile, which refuses "-").
CLI::Validator FileOrStdin() {
  return CLI::Validator(
      [](std::string& path) { return path == "-" ? std::string() : CLI::ExistingFile(path); }, "FILE|-");
}

// A job, policy or experiment id as the API writes them: 1 to 18 decimal digits, no leading zero
// (docs/http.md), checked here by the daemon's own rule (store::ParseId) so that `wait ''` is a usage
// error, not a request to another route.
CLI::Validator IdCheck() {
  return CLI::Validator(
      [](std::string& id) -> std::string {
        const auto parsed = store::ParseId(id);  // the daemon's own rule
        return parsed ? "" : "'" + id + "': " + parsed.error().message;
      },
      "ID");
}

// A file or flag value `what` as JSON (base::ParseJson): a usage error (exit 2) when it is not JSON or
// nests deeper than base::kMaxJsonDepth levels.
base::Result<nlohmann::json> ParseJsonText(const std::string& text, const std::string& what) {
  auto parsed = base::ParseJson(text);
  if (!parsed) return Usage(what + " " + parsed.error().message);
  return std::move(parsed).value();
}

// The file at `path` as JSON, named `what` in its errors (ReadFile, ParseJsonText).
base::Result<nlohmann::json> ReadJsonFile(const std::string& path, const std::string& what) {
  BASE_TRY(text, ReadFile(path));
  return ParseJsonText(*text, what);
}

// A flag value `what` that is JSON, or a bare string (condition shorthands such as noise:0.1); JSON nested
// deeper than base::kMaxJsonDepth levels is a usage error.
base::Result<nlohmann::json> JsonOrString(const std::string& text, const std::string& what) {
  auto parsed = base::ParseJson(text);
  if (parsed) return std::move(parsed).value();
  if (parsed.error().kind == base::JsonError::Kind::kTooDeep)
    return Usage(what + " " + parsed.error().message);
  return nlohmann::json(text);
}

// A reply of the daemon as JSON (base::ParseJson), or a discarded value when it does not read.
nlohmann::json ReplyJson(const std::string& body) {
  auto parsed = base::ParseJson(body);
  return parsed ? std::move(parsed).value() : nlohmann::json(nlohmann::json::value_t::discarded);
}

// `result`, or its error as a usage error about `what` ("--robot: stiffness_N_per_m: must be ...").
template <class T>
base::Result<T> OrUsage(base::Result<T> result, const std::string& what) {
  if (result) return result;
  const base::Error& e = result.error();
  return Usage(what + ": " + (e.field.empty() ? "" : e.field + ": ") + e.message);
}

// ---- the verbs' arguments -------------------------------------------------------------------------

// The options of the local runs (eval, trajectory).
struct LocalFlags {
  std::string policy_path;
  std::string condition;
  std::string episode;
  std::string robot;
  std::string task;
  uint64_t seed = 0;
  double fps = 30.0;
  bool csv = false;  // trajectory: one row per frame (sim::TrajectoryCsv)
};

constexpr const char* kDefaultUrl = "http://127.0.0.1:8080";

// How a client verb prints the daemon's reply: `table` for people (tables, a job's key: value lines),
// `json` the daemon's reply, `csv` the table's rows (or the daemon's own CSV where the route has one).
enum class Format { kTable, kJson, kCsv };

// -o's values and what each means, in the order of the help.
constexpr std::pair<std::string_view, Format> kFormats[] = {
    {"table", Format::kTable}, {"json", Format::kJson}, {"csv", Format::kCsv}};

// -o's values, separated by `separator`.
std::string FormatNames(std::string_view separator) {
  std::string names;
  for (const auto& [name, format] : kFormats)
    names += (names.empty() ? "" : std::string(separator)) + std::string(name);
  return names;
}

// The options every client verb has, before or after the verb.
struct ClientFlags {
  std::string url;                      // --url, else $TENSEGRITY_URL, else kDefaultUrl
  std::string token_file;               // --token-file; else Token() looks further (docs/cli.md, "The token")
  bool json = false;                    // --json, the same as -o json
  std::string output;                   // -o, --output: one of kFormats ("" when not given)
  Format format = Format::kTable;       // from --json and -o (ResolveFormat)
  std::string seed_format = "integer";  // --seed-format: integer, or string (seeds as digits)
};

// Every value the verbs' options and arguments fill. One call runs one verb, so the verbs share one
// struct (a value two verbs have, such as --limit, is one member); each initial value is the default
// the help shows.
struct Args {
  LocalFlags local;       // eval, trajectory
  ClientFlags client;     // the client verbs, and trajectory with --policy-id
  std::string id;         // the client verbs' positional id
  std::string policy_id;  // trajectory --policy-id
  std::string spec_path;  // optimize, submit, experiment create: --spec
  bool dry_run = false;   // submit --dry-run
  int threads = 0;        // optimize
  bool quiet = false;     // optimize, wait, submit --wait, experiment wait
  bool submit_wait = false;
  bool all = false;   // the listings: follow the pages past --limit
  std::string shell;  // completion
  std::string spec_block;
  bool spec_markdown = false;
  bench::BenchOptions bench;
  std::string status_filter;  // jobs --status
  std::string job_filter;     // policies --job
  int64_t limit = 50;         // jobs, policies, events, experiments
  int64_t extend_generations = 0;
  int64_t extend_evaluations = 0;
  bool history_csv = false;
  int64_t events_after = 0;
  std::string evaluate_condition;
  std::string evaluate_episode;
  std::vector<uint64_t> evaluate_seeds;
  int64_t evaluate_count = 0;
  uint64_t evaluate_first_seed = 0;
  std::vector<std::string> evaluate_sweeps;
  bool evaluate_wait = false;
  int test_seeds = 0;
  double test_start_jitter_m = 0.0;
  std::string export_table{jobs::kExperimentCsvTables[0]};
  std::string export_file;
  std::string backup_file;
};

// ---- the verb table's row -------------------------------------------------------------------------

// How a successful reply is shown without --json.
enum class View {
  kJob,
  kJobs,
  kPolicies,
  kHistory,
  kEvents,
  kJson,
  kRaw,
  kDeleted,
  kExperiment,
  kExperiments
};

// A local verb runs here; a client verb talks to a daemon (with --url, --token-file and --json); a
// group only holds verbs (experiment create, ...).
enum class VerbKind { kLocal, kClient, kGroup };

// The daemon a client verb talks to: the client at the resolved URL with its token, and the flags its
// replies are printed with.
struct Daemon {
  server::ApiClient client;
  ClientFlags flags;
};

// What a verb sends to its route besides the path: query parameters (percent-encoded by ApiClient), a
// query string appended after '?' as written, and a POST's JSON body.
struct Request {
  std::vector<std::pair<std::string, std::string>> query = {};
  std::string raw_query = "";
  std::string body = "{}";
};

struct Call;

// One verb of the CLI, everything main() knows of it: `group` is "" for a top-level verb, else the
// group verb it sits under; `id_help`, for a client verb, is the help of its required positional id
// ("" for none); `add` adds its own options; `method` and `path` are the daemon route it calls, with
// {id} its id; `request` builds what it sends there (none: an empty query and "{}"); `run` runs it
// (none: send `request` to the route and print the reply in `view`).
struct Verb {
  const char* group = "";
  const char* name;
  const char* help;
  VerbKind kind;
  const char* id_help = "";
  void (*add)(CLI::App& command, Args& args) = nullptr;
  const char* method = "";
  const char* path = "";
  base::Result<Request> (*request)(const Call& call) = nullptr;
  int (*run)(const Call& call) = nullptr;
  View view = View::kJson;
};

// A verb chosen on the command line: its row, the parsed arguments, its subcommand (which options
// were given) and, for a client verb, its daemon.
struct Call {
  const Verb& verb;
  const Args& args;
  const CLI::App& command;
  Daemon* daemon = nullptr;
};

// The route of one job, and of one experiment.
constexpr const char* kJobPath = "/v1/jobs/{id}";
constexpr const char* kExperimentPath = "/v1/experiments/{id}";

// ---- local simulation -----------------------------------------------------------------------------

// Returns the --policy option (required unless the caller says otherwise).
CLI::Option* AddLocalFlags(CLI::App& command, LocalFlags& flags, bool with_fps) {
  CLI::Option* policy =
      command
          .add_option("--policy", flags.policy_path, "policy JSON file (cables and/or genome; - for stdin)")
          ->required();
  command.add_option("--condition", flags.condition, "condition JSON or shorthand (default: the policy's)");
  command.add_option("--episode", flags.episode, "episode JSON (default: the policy's, else DESIGN.md §6)");
  command.add_option("--robot", flags.robot, "robot JSON (default: the policy's, else DESIGN.md §4)");
  command.add_option("--task", flags.task,
                     "task JSON, objective.task (default: the policy's, else distance; docs/evaluation.md)");
  command.add_option("--seed", flags.seed, "evaluation seed (noise, start jitter and the task's goal)");
  if (with_fps) {
    command.add_option("--fps", flags.fps, "frames per second")->check(CLI::Range(1.0, 1000.0));
    command.add_flag("--csv", flags.csv, "CSV, one row per frame (columns: docs/http.md), instead of JSON");
  }
  return policy;
}

// The robot, condition, episode and policy of a local run: flags first, then the policy file's own
// blocks, then the defaults.
struct LocalRun {
  sim::RobotSpec robot;
  sim::Condition condition;
  sim::Episode episode;
  base::Task task;
  sim::Policy policy;
};

base::Result<LocalRun> LoadLocalRun(const LocalFlags& flags) {
  BASE_TRY(read, ReadJsonFile(flags.policy_path, "--policy " + flags.policy_path));
  const nlohmann::json file = jobs::PolicyFileInTodaysTerms(*read);
  if (!file.is_object()) return Usage("--policy " + flags.policy_path + ": must hold a JSON object");
  // A block's JSON and where it came from (the flag, the policy file or the defaults).
  using Block = std::pair<nlohmann::json, std::string>;
  auto block = [&](const std::string& flag_value, const std::string& key,
                   const std::string& flag) -> base::Result<Block> {
    if (!flag_value.empty()) {
      BASE_TRY(value, JsonOrString(flag_value, flag));
      return Block(*value, flag);
    }
    if (file.contains(key) && !file.at(key).is_null()) return Block(file.at(key), flags.policy_path);
    return Block(nlohmann::json::object(), "default");
  };
  LocalRun run;
  BASE_TRY(robot, block(flags.robot, "robot", "--robot"));
  BASE_TRY(robot_spec, OrUsage(sim::RobotFromJson(robot->first), robot->second));
  run.robot = *robot_spec;
  BASE_TRY(condition, block(flags.condition, "condition", "--condition"));
  BASE_TRY(condition_value, OrUsage(sim::ConditionFromJson(condition->first), condition->second));
  run.condition = *condition_value;
  BASE_TRY(episode, block(flags.episode, "episode", "--episode"));
  BASE_TRY(episode_value, OrUsage(sim::EpisodeFromJson(episode->first), episode->second));
  run.episode = *episode_value;
  BASE_TRY(task, block(flags.task, "task", "--task"));
  base::FieldErrors task_errors;
  run.task = base::TaskFields().Read(task->first, "task", task_errors);
  if (!task_errors.empty()) {
    return Usage(task->second + ": " + task_errors.front().field + " " + task_errors.front().message);
  }
  if (!file.is_object() || (!file.contains("cables") && !file.contains("genome")))
    return Usage("--policy " + flags.policy_path + ": needs \"cables\" or \"genome\"");
  BASE_TRY(policy, OrUsage(sim::PolicyFromJson(file, run.robot), "--policy " + flags.policy_path));
  run.policy = *policy;
  return run;
}

int RunEval(const Call& call) {
  const auto loaded = LoadLocalRun(call.args.local);
  if (!loaded) return UsageFailure(loaded.error());
  const LocalRun& run = *loaded;
  sim::SettledCache cache;
  const uint64_t seed = call.args.local.seed;
  const sim::Evaluation evaluation = sim::Evaluate(run.robot, run.condition, run.episode, run.policy, seed,
                                                   &cache, {}, sim::DrawGoal(run.task, seed));
  // The evaluation, and its fitness under the task (what a job of that task reports).
  nlohmann::json out = sim::ToJson(evaluation, run.condition, run.episode);
  out["task"] = base::TaskFields().Write(run.task);
  out["fitness_m"] = sim::TaskFitness_m(run.task, evaluation);
  std::cout << out.dump(2) << "\n";
  return 0;
}

// The trajectory of a policy file, simulated here.
int RunLocalTrajectory(const LocalFlags& flags) {
  const auto loaded = LoadLocalRun(flags);
  if (!loaded) return UsageFailure(loaded.error());
  const LocalRun& run = *loaded;
  const sim::Trajectory trajectory =
      sim::RecordTrajectory(run.robot, run.condition, run.episode, run.policy, flags.seed, flags.fps, {},
                            sim::DrawGoal(run.task, flags.seed));
  if (flags.csv) {
    std::cout << sim::TrajectoryCsv(trajectory);
  } else {
    std::cout << sim::ToJson(trajectory).dump() << "\n";
  }
  return 0;
}

// The sweep block of `evaluate --sweep FIELD=V1,V2,...` (repeatable): each value JSON if it parses (a
// number), else the string (broken_cable=each); the daemon names a bad field or value.
base::Result<nlohmann::json> SweepBody(const std::vector<std::string>& flags) {
  nlohmann::json sweep = nlohmann::json::object();
  for (const std::string& flag : flags) {
    const size_t equals = flag.find('=');
    if (equals == std::string::npos || equals == 0 || equals + 1 == flag.size()) {
      return Usage("--sweep " + flag + ": must be FIELD=V1,V2,... (e.g. noise=0,0.1 or broken_cable=each)");
    }
    const std::string field = flag.substr(0, equals);
    const std::string values = flag.substr(equals + 1);
    if (values == "each") {
      sweep[field] = "each";
      continue;
    }
    nlohmann::json list = nlohmann::json::array();
    std::stringstream stream(values);
    for (std::string value; std::getline(stream, value, ',');) {
      BASE_TRY(item, JsonOrString(value, "--sweep " + field));
      list.push_back(*item);
    }
    sweep[field] = list;
  }
  return sweep;
}

// ---- progress bar ---------------------------------------------------------------------------------

// The progress line on stderr. On a terminal it is redrawn in place ("\r" frames); elsewhere (a file, a
// pipe, a CI log) no frames are written, only the last line, once, when the wait ends. `quiet`: nothing.
class ProgressLine {
 public:
  explicit ProgressLine(bool quiet) : quiet_(quiet), terminal_(isatty(STDERR_FILENO) == 1) {}

  // Shows `line` now (on a terminal) and keeps it as the last.
  void Draw(std::string line) {
    if (quiet_) return;
    last_ = std::move(line);
    if (!terminal_) return;
    std::fprintf(stderr, "\r%s   ", last_.c_str());
    std::fflush(stderr);
  }

  // Ends the line: a newline after the frames, else the last line alone.
  void End() {
    if (quiet_ || last_.empty()) return;
    if (terminal_) {
      std::fputs("\n", stderr);
    } else {
      std::fprintf(stderr, "%s\n", last_.c_str());
    }
  }

 private:
  bool quiet_;
  bool terminal_;
  std::string last_;
};

// A progress line: generation, evaluations, best and, while the job runs, the eta (a paused, cancelled
// or ended job has none that means anything).
std::string ProgressText(int64_t generation, std::optional<int64_t> generations, int64_t evaluations,
                         std::optional<double> fraction, std::optional<double> best_m,
                         std::optional<double> eta_s, bool running) {
  constexpr int kWidth = 24;
  std::string bar;
  if (fraction) {
    const int filled = static_cast<int>(kWidth * std::clamp(*fraction, 0.0, 1.0));
    bar = "[" + std::string(filled, '#') + std::string(kWidth - filled, ' ') + "] ";
  }
  std::string eta;
  if (running) {
    eta = "  eta " +
          (eta_s ? std::to_string(static_cast<int64_t>(std::lround(*eta_s))) + " s" : std::string("-"));
  }
  return bar + "generation " + std::to_string(generation) +
         (generations ? "/" + std::to_string(*generations) : "") + "  evaluations " +
         std::to_string(evaluations) + "  best " + (best_m ? std::to_string(*best_m) : "-") + " m" + eta;
}

// ---- optimize -------------------------------------------------------------------------------------

int RunOptimize(const Call& call) {
  const std::string& spec_path = call.args.spec_path;
  const bool quiet = call.args.quiet;
  const auto spec_json = ReadJsonFile(spec_path, "--spec " + spec_path);
  if (!spec_json) return UsageFailure(spec_json.error());
  auto spec = jobs::ParseJobSpec(*spec_json);
  if (!spec) {
    std::string message = "--spec " + spec_path + ": invalid job spec";
    for (const auto& e : spec.error().errors) message += "\n  " + e.field + ": " + e.message;
    if (spec.error().errors.empty()) message += ": " + spec.error().message;
    return UsageFailure(Usage(message));
  }
  const std::optional<int64_t> generations = spec->budget.generations;
  const auto limit = [](std::optional<int64_t> n) { return n ? std::optional<double>(*n) : std::nullopt; };
  ProgressLine line(quiet);
  auto result = jobs::RunJobLocally(*spec, call.args.threads, [&](const jobs::LocalProgress& p) {
    line.Draw(ProgressText(p.generation, generations, p.evaluations,
                           store::BudgetFraction(p.generation, p.evaluations, limit(generations),
                                                 limit(spec->budget.evaluations)),
                           p.best_so_far_m, p.eta_s, true));
  });
  line.End();
  if (!result) {
    std::cerr << "tensegrity: optimize failed: " << result.error().message << "\n";
    return 1;
  }
  std::cout << result->dump(2) << "\n";
  return 0;
}

// ---- client verbs ---------------------------------------------------------------------------------

// Exit codes of the client verbs: 0 success, 1 the daemon answered with an error (or the job waited
// for did not complete), 2 a usage or input error, 3 no daemon answered at the URL.
constexpr int kDaemonError = 1;
constexpr int kUnreachable = 3;

// The default token file of a daemon started here with its default --db (data/tensegrity.db).
constexpr const char* kDefaultTokenFile = "data/tensegrity.token";

// True for a URL whose host is loopback: localhost, 127.0.0.0/8 written as a dotted quad, or [::1]. The
// host is parsed, not matched as a prefix: 127.attacker.example is not loopback.
bool IsLoopbackUrl(const std::string& url) {
  const size_t scheme = url.find("://");
  std::string authority = url.substr(scheme == std::string::npos ? 0 : scheme + 3);
  authority = authority.substr(0, authority.find_first_of("/?#"));
  if (const size_t at = authority.rfind('@'); at != std::string::npos) authority = authority.substr(at + 1);
  std::string host;
  if (!authority.empty() && authority.front() == '[') {
    const size_t close = authority.find(']');
    if (close == std::string::npos) return false;
    host = authority.substr(1, close - 1);
  } else {
    host = authority.substr(0, authority.find(':'));
  }
  std::transform(host.begin(), host.end(), host.begin(), [](unsigned char c) { return std::tolower(c); });
  if (host == "localhost" || host == "::1") return true;
  in_addr address{};
  return inet_pton(AF_INET, host.c_str(), &address) == 1 && (ntohl(address.s_addr) >> 24) == 127;
}

// The bearer token, first found of: --token-file, $TENSEGRITY_TOKEN (the token itself),
// $TENSEGRITY_TOKEN_FILE, and the daemon's default file data/tensegrity.token in the working folder, the
// last for a loopback URL only (a token made for a local daemon is never sent elsewhere). "" if none.
base::Result<std::string> Token(const ClientFlags& flags) {
  std::string token;
  const char* env_token = std::getenv("TENSEGRITY_TOKEN");
  const char* env_file = std::getenv("TENSEGRITY_TOKEN_FILE");
  if (!flags.token_file.empty()) {
    BASE_TRY(text, ReadFile(flags.token_file));
    token = *text;
  } else if (env_token != nullptr && *env_token != '\0') {
    token = env_token;
  } else if (env_file != nullptr && *env_file != '\0') {
    BASE_TRY(text, ReadFile(env_file));
    token = *text;
  } else if (IsLoopbackUrl(flags.url) && std::filesystem::exists(kDefaultTokenFile)) {
    BASE_TRY(text, ReadFile(kDefaultTokenFile));
    token = *text;
  }
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  return token;
}

// The "host:port" of a URL, for the hint that starts a daemon there.
std::string HostPort(const std::string& url) {
  std::string rest = url.substr(url.find("://") == std::string::npos ? 0 : url.find("://") + 3);
  return rest.substr(0, rest.find('/'));
}

// Prints why a request failed, and returns the exit code: no answer (3) or an HTTP error (1).
int PrintFailure(const server::ClientResponse& response, const std::string& url) {
  if (!response.ok) {
    std::cerr << "tensegrity: cannot reach " << url << ": " << response.error
              << "; is tensegrityd running? start it with: tensegrityd --db data/tensegrity.db --listen "
              << HostPort(url) << "\n";
    return kUnreachable;
  }
  nlohmann::json problem = ReplyJson(response.body);
  std::cerr << "tensegrity: HTTP " << response.status;
  if (!problem.is_discarded() && problem.is_object()) {
    std::cerr << ": " << problem.value("detail", "");
    for (const auto& e : problem.value("errors", nlohmann::json::array())) {
      std::cerr << "\n  " << e.value("field", "") << ": " << e.value("message", "");
    }
  }
  if (response.status == 401) {
    std::cerr << "\n  the token: --token-file FILE, $TENSEGRITY_TOKEN, $TENSEGRITY_TOKEN_FILE, or "
              << kDefaultTokenFile << " here for a loopback --url (docs/cli.md)";
  }
  std::cerr << "\n";
  return kDaemonError;
}

// A 2xx reply whose body is not the JSON object expected: printed as a daemon error (exit 1).
int PrintBadReply(const server::ClientResponse& response) {
  auto parsed = base::ParseJson(response.body);
  std::cerr << "tensegrity: HTTP " << response.status << ": the reply "
            << (parsed ? std::string("is not a JSON object") : parsed.error().message) << "\n";
  return kDaemonError;
}

bool Succeeded(const server::ClientResponse& response) {
  return response.ok && response.status >= 200 && response.status < 300;
}

// The daemon of `flags`: at --url, else $TENSEGRITY_URL, else kDefaultUrl, with the token of Token().
base::Result<Daemon> Connect(ClientFlags flags) {
  if (flags.url.empty()) {
    const char* env = std::getenv("TENSEGRITY_URL");
    flags.url = env != nullptr && *env != '\0' ? env : kDefaultUrl;
  }
  BASE_TRY(token, Token(flags));
  return Daemon{server::ApiClient(flags.url, *token), flags};
}

// A route's path template with `id` in its {id} (as given: the daemon checks it).
std::string Expand(std::string path, const std::string& id) {
  if (const size_t at = path.find("{id}"); at != std::string::npos) path.replace(at, 4, id);
  return path;
}

// What the call's verb sends (its `request`, else an empty query and "{}").
base::Result<Request> MakeRequest(const Call& call) {
  if (call.verb.request == nullptr) return Request{};
  return call.verb.request(call);
}

// Sends `request` to the call's route, with `id` in the path; returns the reply.
server::ClientResponse Send(const Call& call, const Request& request, const std::string& id) {
  server::ApiClient& client = call.daemon->client;
  std::string path = Expand(call.verb.path, id);
  if (!request.raw_query.empty()) path += "?" + request.raw_query;
  const std::string_view method = call.verb.method;
  if (method == "POST") return client.Post(path, request.body);
  if (method == "DELETE") return client.Delete(path);
  return request.query.empty() ? client.Get(path) : client.Get(path, request.query);
}

// Sends what the call's verb sends to its route, with `id` in the path; returns the reply.
base::Result<server::ClientResponse> Send(const Call& call, const std::string& id) {
  BASE_TRY(request, MakeRequest(call));
  return Send(call, *request, id);
}

// Send for the verb's positional id.
base::Result<server::ClientResponse> Send(const Call& call) { return Send(call, call.args.id); }

// A cell of a table: numbers in their shortest form (fitness to the millimetre), null and "" as "-".
std::string Cell(const nlohmann::json& value, bool metres = false) {
  if (value.is_null()) return "-";
  if (value.is_string()) return value.get<std::string>().empty() ? "-" : value.get<std::string>();
  if (metres && value.is_number()) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3f", value.get<double>());
    return text;
  }
  return value.dump();
}

// What a listing shows: a header and rows of cells (Cell), printed as a table or as CSV.
struct Table {
  std::vector<std::string> header = {};
  std::vector<std::vector<std::string>> rows = {};
};

// A CSV field (RFC 4180): quoted when it holds a comma, a quote or a line break; "-" (no value) empty.
std::string CsvField(const std::string& cell) {
  if (cell == "-") return "";
  if (cell.find_first_of(",\"\r\n") == std::string::npos) return cell;
  std::string quoted = "\"";
  for (char c : cell) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

// Prints the header and the rows as CSV.
void PrintCsv(const Table& table) {
  auto line = [](const std::vector<std::string>& cells) {
    std::string text;
    for (size_t c = 0; c < cells.size(); ++c) text += (c == 0 ? "" : ",") + CsvField(cells[c]);
    std::cout << text << "\n";
  };
  line(table.header);
  for (const auto& row : table.rows) line(row);
}

// Prints rows under a header, each column as wide as its widest cell.
void PrintTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width(header.size());
  for (size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
  for (const auto& row : rows) {
    for (size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string text;
    for (size_t c = 0; c < cells.size(); ++c) {
      text += cells[c];
      if (c + 1 < cells.size()) text += std::string(width[c] - cells[c].size() + 2, ' ');
    }
    std::cout << text << "\n";
  };
  line(header);
  for (const auto& row : rows) line(row);
}

nlohmann::json Field(const nlohmann::json& object, const char* key) {
  return object.is_object() && object.contains(key) ? object.at(key) : nlohmann::json(nullptr);
}

std::string Algorithm(const nlohmann::json& job) {
  return Cell(Field(Field(Field(job, "spec"), "algorithm"), "name"));
}

// An evaluation job's levels, one row each: what the level changes, the distance over seeds (mean, sd,
// 95 % CI, median), the mean fitness under the job's task (the distance's for distance) and how the policy
// moved and loaded its hardware (means; maxima of peak tension and motor speed).
void PrintEvaluationLevels(const nlohmann::json& levels) {
  if (!levels.is_array() || levels.empty()) return;
  std::vector<std::vector<std::string>> rows;
  for (const auto& level : levels) {
    const nlohmann::json distance = Field(level, "distance_m");
    const std::string condition = Field(level, "field").is_null()
                                      ? "-"
                                      : Cell(Field(level, "field")) + "=" + Cell(Field(level, "value"));
    const std::string ci = Field(distance, "ci95_low").is_null()
                               ? "-"
                               : "[" + Cell(Field(distance, "ci95_low"), true) + ", " +
                                     Cell(Field(distance, "ci95_high"), true) + "]";
    rows.push_back(
        {Cell(Field(level, "level")), condition,
         Cell(Field(level, "runs")) + "/" + Cell(Field(level, "seeds")), Cell(Field(distance, "mean"), true),
         Cell(Field(distance, "sd"), true), ci, Cell(Field(distance, "median"), true),
         Cell(Field(Field(level, "fitness_m"), "mean"), true), Cell(Field(level, "froude_number_mean"), true),
         Cell(Field(level, "rotation_rate_rpm_mean"), true),
         Cell(Field(level, "airborne_fraction_mean"), true), Cell(Field(level, "peak_tension_N_max"), true),
         Cell(Field(level, "peak_motor_speed_m_s_max"), true)});
  }
  std::cout << "\n";
  PrintTable({"level", "condition", "runs", "mean_m", "sd_m", "ci95_m", "median_m", "fitness_m", "froude",
              "rpm", "airborne", "max_tension_N", "max_motor_m_s"},
             rows);
}

// A job in a few key: value lines: what it is, where it stands, and the eta only while it runs.
std::vector<std::pair<std::string, std::string>> JobSummaryLines(const nlohmann::json& job) {
  const nlohmann::json progress = Field(job, "progress");
  const nlohmann::json budget = Field(Field(job, "spec"), "budget");
  const std::string state = Cell(Field(job, "state"));
  std::string generation = Cell(Field(progress, "generation"));
  if (!Field(budget, "generations").is_null()) generation += " / " + Cell(Field(budget, "generations"));
  std::string evaluations = Cell(Field(progress, "evaluations"));
  if (!Field(budget, "evaluations").is_null()) evaluations += " / " + Cell(Field(budget, "evaluations"));
  std::vector<std::pair<std::string, std::string>> lines = {
      {"job", Cell(Field(job, "id"))},    {"name", Cell(Field(job, "name"))},
      {"kind", Cell(Field(job, "kind"))}, {"state", state},
      {"algorithm", Algorithm(job)},      {"generation", generation},
      {"evaluations", evaluations},       {"best_fitness_m", Cell(Field(progress, "best_fitness_m"), true)}};
  // What the fitness measures, when not the distance: the task (an optimisation job's objective.task, an
  // evaluation job's task), as JSON.
  const nlohmann::json spec = Field(job, "spec");
  const nlohmann::json task = Field(Field(spec, "objective"), "task").is_object()
                                  ? Field(Field(spec, "objective"), "task")
                                  : Field(spec, "task");
  if (task.is_object() && Field(task, "kind") != "distance") lines.emplace_back("task", task.dump());
  // The held-out test of the best beside its training fitness: mean, 95 % CI, seeds and perturbation.
  const nlohmann::json test = Field(job, "best_test");
  if (test.is_object()) {
    const nlohmann::json ci = Field(test, "ci95_m");
    const std::string interval = ci.is_array() && ci.size() == 2 && ci[0].is_number()
                                     ? "[" + Cell(ci[0], true) + ", " + Cell(ci[1], true) + "]"
                                     : "-";
    lines.emplace_back("test_mean_m", Cell(Field(test, "mean_m"), true) + "  95 % CI " + interval + " on " +
                                          Cell(Field(test, "seeds")) + " held-out seeds, start_jitter_m " +
                                          Cell(Field(Field(test, "perturbation"), "start_jitter_m")));
    if (!Field(test, "froude_number_mean").is_null()) {
      lines.emplace_back("test_froude_rpm", Cell(Field(test, "froude_number_mean"), true) +
                                                " (Froude number), " +
                                                Cell(Field(test, "rotation_rate_rpm_mean"), true) + " rpm");
    }
  }
  if (state == "running" && !Field(progress, "eta_s").is_null()) {
    lines.emplace_back("eta_s", std::to_string(std::lround(Field(progress, "eta_s").get<double>())));
  }
  lines.emplace_back("updated_at", Cell(Field(job, "updated_at")));
  if (!Field(job, "error").is_null()) lines.emplace_back("error", Cell(Field(job, "error")));
  return lines;
}

// A job's summary lines, then an evaluation job's levels.
void PrintJobSummary(const nlohmann::json& job) {
  for (const auto& [key, value] : JobSummaryLines(job))
    std::printf("%-15s %s\n", (key + ":").c_str(), value.c_str());
  PrintEvaluationLevels(Field(job, "levels"));
}

// A job's summary lines as one CSV row under their keys.
Table JobSummaryTable(const nlohmann::json& job) {
  Table table{.rows = {{}}};
  for (const auto& [key, value] : JobSummaryLines(job)) {
    table.header.push_back(key);
    table.rows.front().push_back(value);
  }
  return table;
}

// ---- experiments (docs/experiments.md) ------------------------------------------------------------

// A statistic to four significant digits ("-" for null).
std::string Significant(const nlohmann::json& value) {
  if (!value.is_number()) return Cell(value);
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value.get<double>());
  return text;
}

// The header of the arms table, and its rows for one measure (summary, or summary.test).
std::vector<std::string> ArmsHeader() {
  return {"arm", "completed", "n_eff", "mean_m", "sd_m", "ci95_m", "median_m", "q1_m", "q3_m"};
}
std::vector<std::vector<std::string>> ArmRows(const nlohmann::json& block) {
  std::vector<std::vector<std::string>> arms;
  for (const auto& arm : Field(block, "arms")) {
    const nlohmann::json ci = Field(arm, "ci95_m");
    const std::string interval =
        ci.is_array() && ci.size() == 2 ? "[" + Cell(ci[0], true) + ", " + Cell(ci[1], true) + "]" : "-";
    arms.push_back({Cell(Field(arm, "arm")), Cell(Field(arm, "completed")) + "/" + Cell(Field(arm, "runs")),
                    Cell(Field(arm, "n_eff")), Cell(Field(arm, "final_mean_m"), true),
                    Cell(Field(arm, "final_sd_m"), true), interval, Cell(Field(arm, "final_median_m"), true),
                    Cell(Field(arm, "final_q1_m"), true), Cell(Field(arm, "final_q3_m"), true)});
  }
  return arms;
}

// The arms table and the comparisons table of one measure of an experiment's summary (summary, or
// summary.test), under `title`.
void PrintExperimentMeasure(const nlohmann::json& block, const std::string& title) {
  std::cout << "\n" << title << ":\n";
  PrintTable(ArmsHeader(), ArmRows(block));
  // A p-value, or why it is absent ("identical_runs", "algorithm_differs", ...).
  const auto p_or_reason = [](const nlohmann::json& c, const char* p, const char* absent) {
    return Field(c, p).is_null() && Field(c, absent).is_string() ? Cell(Field(c, absent))
                                                                 : Significant(Field(c, p));
  };
  std::vector<std::vector<std::string>> comparisons;
  for (const auto& c : Field(block, "comparisons")) {
    comparisons.push_back(
        {Cell(Field(c, "a")), Cell(Field(c, "b")), Cell(Field(c, "mean_difference_m"), true),
         Significant(Field(c, "effect_size")), Significant(Field(c, "t")), Significant(Field(c, "df")),
         p_or_reason(c, "p_value", "welch_absent"), Significant(Field(c, "p_value_holm")),
         Significant(Field(c, "mann_whitney_u")), Significant(Field(c, "a12")),
         p_or_reason(c, "mann_whitney_p", "mann_whitney_absent"),
         Significant(Field(c, "mann_whitney_p_holm")), Cell(Field(c, "pairs")),
         p_or_reason(c, "wilcoxon_p", "wilcoxon_absent"), Significant(Field(c, "wilcoxon_p_holm")),
         p_or_reason(c, "runs_for_80_power", "runs_for_80_power_absent")});
  }
  if (!comparisons.empty()) {
    std::cout
        << "\nComparisons (two-sided; *_holm: Holm-adjusted over all pairs of arms; Welch's t-test; "
           "Mann-Whitney U; Wilcoxon signed-rank of the real pairs, runs with the same algorithm, objective "
           "and seed; runs_80: runs per arm for 80 % power at this effect; docs/experiments.md):\n";
    PrintTable({"a", "b", "diff_m", "cohens_d", "t", "df", "p_welch", "p_welch_holm", "U", "A12", "p_mw",
                "p_mw_holm", "pairs", "p_wilcoxon", "p_wilcoxon_holm", "runs_80"},
               comparisons);
  }
}

// An experiment: its state and progress, then the arms and comparisons tables on the held-out test
// fitness (what to compare on), then on the training fitness.
void PrintExperiment(const nlohmann::json& experiment) {
  const nlohmann::json progress = Field(experiment, "progress");
  const nlohmann::json summary = Field(experiment, "summary");
  std::printf(
      "experiment %s  %s  state %s  jobs %s/%s completed  (%.0f %% of the budgets)\n",
      Cell(Field(experiment, "id")).c_str(), Cell(Field(experiment, "name")).c_str(),
      Cell(Field(experiment, "state")).c_str(), Cell(Field(progress, "completed")).c_str(),
      Cell(Field(progress, "jobs")).c_str(),
      100.0 * (Field(progress, "fraction").is_number() ? progress.at("fraction").get<double>() : 0.0));
  PrintExperimentMeasure(
      Field(summary, "test"),
      "Held-out test fitness of each run's best (compare on this; completed: runs tested)");
  PrintExperimentMeasure(summary, "Training fitness (each run's best as found: the luckiest draw)");
}

// ---- replies --------------------------------------------------------------------------------------

// The arms tables of an experiment as one table: the held-out test's rows, then the training fitness's,
// each with its measure (test, training).
Table ExperimentArmsTable(const nlohmann::json& experiment) {
  Table table{.header = ArmsHeader()};
  table.header.insert(table.header.begin(), "measure");
  const nlohmann::json summary = Field(experiment, "summary");
  for (const auto& [measure, block] :
       {std::pair{"test", Field(summary, "test")}, std::pair{"training", summary}}) {
    for (std::vector<std::string>& row : ArmRows(block)) {
      row.insert(row.begin(), measure);
      table.rows.push_back(std::move(row));
    }
  }
  return table;
}

// The jobs of GET /v1/jobs, one row each.
Table JobsTable(const nlohmann::json& body) {
  Table table{.header = {"id", "name", "state", "algorithm", "generation", "evaluations", "best_fitness_m",
                         "updated_at"}};
  for (const auto& job : Field(body, "jobs")) {
    const nlohmann::json progress = Field(job, "progress");
    table.rows.push_back({Cell(Field(job, "id")), Cell(Field(job, "name")), Cell(Field(job, "state")),
                          Algorithm(job), Cell(Field(progress, "generation")),
                          Cell(Field(progress, "evaluations")), Cell(Field(progress, "best_fitness_m"), true),
                          Cell(Field(job, "updated_at"))});
  }
  return table;
}

// The policies of GET /v1/policies, one row each.
Table PoliciesTable(const nlohmann::json& body) {
  Table table{.header = {"id", "job_id", "generation", "fitness_m", "created_at"}};
  for (const auto& policy : Field(body, "policies")) {
    table.rows.push_back({Cell(Field(policy, "id")), Cell(Field(policy, "job_id")),
                          Cell(Field(policy, "generation")), Cell(Field(policy, "fitness_m"), true),
                          Cell(Field(policy, "created_at"))});
  }
  return table;
}

// A job's history, one row per generation.
Table HistoryTable(const nlohmann::json& body) {
  Table table{.header = {"generation", "evaluations", "best_m", "best_so_far_m", "froude", "mean_m",
                         "median_m", "worst_m"}};
  for (const auto& row : Field(body, "history")) {
    table.rows.push_back({Cell(Field(row, "generation")), Cell(Field(row, "evaluations")),
                          Cell(Field(row, "best_m"), true), Cell(Field(row, "best_so_far_m"), true),
                          Cell(Field(row, "best_so_far_froude_number"), true),
                          Cell(Field(row, "mean_m"), true), Cell(Field(row, "median_m"), true),
                          Cell(Field(row, "worst_m"), true)});
  }
  return table;
}

// A page of a job's event log, one row per event.
Table EventsTable(const nlohmann::json& body) {
  Table table{.header = {"id", "at", "kind", "message"}};
  for (const auto& event : Field(body, "events")) {
    table.rows.push_back({Cell(Field(event, "id")), Cell(Field(event, "at")), Cell(Field(event, "kind")),
                          Cell(Field(event, "message"))});
  }
  return table;
}

// The experiments of GET /v1/experiments, one row each.
Table ExperimentsTable(const nlohmann::json& body) {
  Table table{.header = {"id", "name", "arms", "runs", "jobs", "created_at"}};
  for (const auto& e : Field(body, "experiments")) {
    table.rows.push_back({Cell(Field(e, "id")), Cell(Field(e, "name")),
                          std::to_string(Field(e, "arms").size()), Cell(Field(e, "runs")),
                          Cell(Field(e, "jobs")), Cell(Field(e, "created_at"))});
  }
  return table;
}

// The rows of a listing view (jobs, policies, history, events, experiments, a job, an experiment's arms).
Table ViewTable(View view, const nlohmann::json& body) {
  switch (view) {
    case View::kJob:
      return JobSummaryTable(body);
    case View::kJobs:
      return JobsTable(body);
    case View::kPolicies:
      return PoliciesTable(body);
    case View::kHistory:
      return HistoryTable(body);
    case View::kEvents:
      return EventsTable(body);
    case View::kExperiment:
      return ExperimentArmsTable(body);
    case View::kExperiments:
      return ExperimentsTable(body);
    case View::kJson:
    case View::kRaw:
    case View::kDeleted:
      break;
  }
  BASE_DEMAND(false);  // Supports(): these views have no table
  return {};
}

// True when a reply shown in `view` can be printed in `format`: JSON replies (best, population, ...) in
// json (and table: their JSON), the raw CSV of experiment export in csv (and table), `deleted` in table
// and json; every listing in all three.
bool Supports(View view, Format format) {
  switch (view) {
    case View::kJson:
    case View::kDeleted:
      return format != Format::kCsv;
    case View::kRaw:
      return format != Format::kJson;
    default:
      return true;
  }
}

// A listing's hint that a page follows ("" for none).
std::string MoreHint(View view, const nlohmann::json& body) {
  if (view == View::kEvents && !Field(body, "next_after").is_null())
    return "(more: --all, or --after " + Cell(Field(body, "next_after")) + ")";
  if ((view == View::kJobs || view == View::kPolicies || view == View::kExperiments) &&
      !Field(body, "next_page_token").is_null())
    return "(more: --all, or raise --limit)";
  return "";
}

// Prints a reply's body for people (the table format).
void PrintHuman(View view, const nlohmann::json& body, const std::string& raw) {
  switch (view) {
    case View::kJob:
      PrintJobSummary(body);
      return;
    case View::kExperiment:
      PrintExperiment(body);
      return;
    case View::kDeleted:
      std::cout << "deleted\n";
      return;
    case View::kJson:
      std::cout << body.dump(2) << "\n";
      return;
    case View::kRaw:
      std::cout << raw;
      return;
    default: {
      const Table table = ViewTable(view, body);
      PrintTable(table.header, table.rows);
      if (const std::string hint = MoreHint(view, body); !hint.empty()) std::cout << hint << "\n";
    }
  }
}

// Prints a successful reply's body in the flags' format (Supports(view, format) holds), with its seeds
// as strings of their digits under --seed-format string (base/seeds.h: for jq 1.6 and JavaScript).
void PrintBody(View view, const ClientFlags& flags, const nlohmann::json& reply, const std::string& raw) {
  const Format format = flags.format;
  nlohmann::json with_strings;
  const bool strings = flags.seed_format == "string" && !reply.is_discarded();
  if (strings) {
    with_strings = reply;
    base::WriteSeedsAsStrings(with_strings);
  }
  const nlohmann::json& body = strings ? with_strings : reply;
  if (view == View::kRaw || body.is_discarded()) {
    std::cout << raw << (raw.ends_with('\n') ? "" : "\n");
  } else if (format == Format::kJson) {
    std::cout << body.dump(2) << "\n";
  } else if (format == Format::kCsv) {
    PrintCsv(ViewTable(view, body));
  } else {
    PrintHuman(view, body, raw);
  }
}

// Prints a reply: for 2xx, the body on stdout in the flags' format and `view` (exit 0); otherwise the
// failure on stderr (exit 1 or 3).
int PrintReply(const server::ClientResponse& response, const ClientFlags& flags, View view) {
  if (!Succeeded(response)) return PrintFailure(response, flags.url);
  PrintBody(view, flags, ReplyJson(response.body), response.body);
  return 0;
}

// The whole history at `history_path` (a job's GET /v1/jobs/{id}/history), page after page (the daemon sends
// at most kHistoryPageRows rows a page), as one reply: JSON {"job_id", "history", "next_after": null} or one
// CSV with one header row. A failed page is the reply.
server::ClientResponse WholeHistory(server::ApiClient& client, const std::string& history_path, bool csv) {
  constexpr int64_t kHistoryPageRows = 10000;
  server::ClientResponse whole;
  nlohmann::json rows = nlohmann::json::array();
  for (int64_t after = -1;;) {
    server::ClientResponse page = client.Get(history_path, {{"after", std::to_string(after)},
                                                            {"limit", std::to_string(kHistoryPageRows)},
                                                            {"format", csv ? "csv" : "json"}});
    if (!page.ok || page.status != 200) return page;
    if (csv) {
      // The header once; a page with fewer rows than asked is the last.
      const size_t header_end = page.body.find('\n');
      const std::string body =
          page.body.substr(header_end == std::string::npos ? page.body.size() : header_end + 1);
      if (whole.body.empty())
        whole = page;
      else
        whole.body += body;
      const auto count = static_cast<int64_t>(std::count(body.begin(), body.end(), '\n'));
      if (count < kHistoryPageRows || body.empty()) return whole;
      const size_t last_start = body.rfind('\n', body.size() - 2);
      after = std::stoll(body.substr(last_start == std::string::npos ? 0 : last_start + 1));
      continue;
    }
    nlohmann::json parsed = nlohmann::json::parse(page.body, nullptr, false);
    if (parsed.is_discarded() || !parsed.contains("history")) return page;
    for (auto& row : parsed["history"]) rows.push_back(std::move(row));
    if (!parsed.contains("next_after") || !parsed["next_after"].is_number_integer()) {
      parsed["history"] = std::move(rows);
      page.body = parsed.dump();
      return page;
    }
    after = parsed["next_after"].get<int64_t>();
  }
}

// How a listing pages (docs/http.md): the key of its items, the key of the next page's cursor in a
// reply, and the query parameter that asks for it.
struct Paging {
  const char* items;
  const char* next;
  const char* parameter;
};

Paging PagingOf(View view) {
  switch (view) {
    case View::kJobs:
      return {"jobs", "next_page_token", "page_token"};
    case View::kPolicies:
      return {"policies", "next_page_token", "page_token"};
    case View::kExperiments:
      return {"experiments", "next_page_token", "page_token"};
    case View::kEvents:
      return {"events", "next_after", "after"};
    default:
      BASE_DEMAND(false);  // only the listings page
      return {};
  }
}

// A listing (jobs, policies, events, experiments): one page of --limit items, or with --all every page,
// following the reply's cursor, printed as one reply whose cursor is null.
int RunList(const Call& call) {
  const Paging paging = PagingOf(call.verb.view);
  auto made = MakeRequest(call);
  if (!made) return UsageFailure(made.error());
  Request request = std::move(made).value();
  nlohmann::json whole;
  for (;;) {
    const server::ClientResponse response = Send(call, request, call.args.id);
    if (!Succeeded(response)) return PrintFailure(response, call.daemon->flags.url);
    nlohmann::json page = ReplyJson(response.body);
    if (!page.is_object() || !Field(page, paging.items).is_array()) return PrintBadReply(response);
    const nlohmann::json next = Field(page, paging.next);
    if (whole.is_null()) {
      whole = std::move(page);
    } else {
      for (auto& item : page[paging.items]) whole[paging.items].push_back(std::move(item));
    }
    whole[paging.next] = next;
    if (!call.args.all || next.is_null()) break;
    // The next page: the cursor in place of the previous one.
    std::erase_if(request.query, [&](const auto& parameter) { return parameter.first == paging.parameter; });
    request.query.emplace_back(paging.parameter, next.is_string() ? next.get<std::string>() : next.dump());
  }
  PrintBody(call.verb.view, call.daemon->flags, whole, "");
  return 0;
}

// ---- waiting --------------------------------------------------------------------------------------

bool HasEnded(const std::string& state) {
  return state == "completed" || state == "failed" || state == "cancelled";
}

// The progress line of a job (ProgressText) from its JSON.
std::string JobProgressText(const nlohmann::json& job) {
  const nlohmann::json progress = Field(job, "progress");
  const nlohmann::json generations = Field(Field(Field(job, "spec"), "budget"), "generations");
  auto number = [&](const char* key) {
    return Field(progress, key).is_number() ? std::optional<double>(progress.at(key).get<double>())
                                            : std::nullopt;
  };
  return ProgressText(
      progress.value("generation", int64_t{0}),
      generations.is_number() ? std::optional<int64_t>(generations.get<int64_t>()) : std::nullopt,
      progress.value("evaluations", int64_t{0}), number("fraction"), number("best_fitness_m"),
      number("eta_s"), job.value("state", "") == "running");
}

// Polls the job at `job_path` until it has ended, with a progress line unless `quiet` (ProgressLine);
// then prints it. Exit 0 when it completed.
int WaitForJob(Daemon& daemon, const std::string& job_path, bool quiet) {
  ProgressLine line(quiet);
  for (;;) {
    auto response = daemon.client.Get(job_path);
    if (!Succeeded(response)) {
      line.End();
      return PrintFailure(response, daemon.flags.url);
    }
    const nlohmann::json job = ReplyJson(response.body);
    if (!job.is_object()) return PrintBadReply(response);
    const std::string state = job.value("state", "");
    line.Draw(JobProgressText(job));
    if (HasEnded(state)) {
      line.End();
      PrintReply(response, daemon.flags, View::kJob);
      return state == "completed" ? 0 : kDaemonError;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

// One progress line over all the jobs of an experiment, from its JSON.
std::string ExperimentProgressText(const nlohmann::json& experiment) {
  constexpr int kWidth = 24;
  const nlohmann::json progress = Field(experiment, "progress");
  const double fraction =
      Field(progress, "fraction").is_number() ? progress.at("fraction").get<double>() : 0.0;
  const int filled = static_cast<int>(kWidth * std::clamp(fraction, 0.0, 1.0));
  const nlohmann::json by_state = Field(progress, "by_state");
  char percent[16];
  std::snprintf(percent, sizeof percent, "%3.0f %%", 100.0 * fraction);
  return "[" + std::string(filled, '#') + std::string(kWidth - filled, ' ') + "] " + percent + "  jobs " +
         Cell(Field(progress, "completed")) + "/" + Cell(Field(progress, "jobs")) + " completed  running " +
         (by_state.is_object() ? std::to_string(by_state.value("running", 0)) : "0") + "  evaluations " +
         Cell(Field(progress, "evaluations"));
}

// experiment wait: polls the experiment until every job has ended, with one progress line over all its
// jobs; then prints it. Exit 0 when every job completed.
int RunExperimentWait(const Call& call) {
  Daemon& daemon = *call.daemon;
  ProgressLine line(call.args.quiet);
  for (;;) {
    const auto sent = Send(call);
    if (!sent) return UsageFailure(sent.error());
    const server::ClientResponse& response = *sent;
    if (!Succeeded(response)) {
      line.End();
      return PrintFailure(response, daemon.flags.url);
    }
    const nlohmann::json experiment = ReplyJson(response.body);
    if (!experiment.is_object()) return PrintBadReply(response);
    const std::string state = experiment.value("state", "");
    line.Draw(ExperimentProgressText(experiment));
    if (HasEnded(state)) {
      line.End();
      PrintBody(View::kExperiment, daemon.flags, experiment, response.body);
      return state == "completed" ? 0 : kDaemonError;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

// ---- spec -----------------------------------------------------------------------------------------

// docs/jobs.md's table of the job states (store/records.h).
void PrintLifeCycleTable() {
  std::cout << "| event | what | from | to |\n|---|---|---|---|\n";
  for (const store::JobEventRule& rule : store::JobEventRules()) {
    std::vector<std::string> from;
    for (store::JobState state : rule.from) from.emplace_back(store::ToString(state));
    std::cout << "| " << rule.name << " | " << rule.what << " | " << base::Join(from) << " | "
              << (rule.keeps_state ? "(unchanged)" : std::string(store::ToString(rule.to))) << " |\n";
  }
}

// `tensegrity spec [BLOCK]`: the field reference of the spec files, from the declarations the daemon
// validates with; --markdown prints the tables of docs/jobs.md.
int RunSpec(const Call& call) {
  const std::string& block = call.args.spec_block;
  const bool markdown = call.args.spec_markdown;
  if (markdown && block == "life_cycle") {
    PrintLifeCycleTable();
    return 0;
  }
  std::string names;
  bool found = false;
  for (const jobs::SpecBlock& b : jobs::JobSpecBlocks()) {
    names += (names.empty() ? "" : ", ") + b.name;
    if (!block.empty() && b.name != block) continue;
    found = true;
    if (markdown) {
      std::cout << base::MarkdownTable(b.rows);
    } else {
      std::cout << b.name << ": " << b.description << "\n" << base::TextTable(b.rows) << "\n";
    }
  }
  if (!found) return UsageFailure(Usage("spec: unknown block '" + block + "'; known: " + names));
  if (!markdown && block.empty()) std::cout << "Each algorithm's own fields: docs/algorithms.md.\n";
  return 0;
}

// ---- the verbs' options ---------------------------------------------------------------------------

// -o's values: json, csv or table; a file name (experiment export's -o before) is refused with the
// option that took its place.
CLI::Validator FormatCheck() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        for (const auto& [name, format] : kFormats) {
          if (value == name) return "";
        }
        return "'" + value + "': must be " + FormatNames(", ") +
               " (experiment export writes a file with --output-file FILE)";
      },
      FormatNames("|"));
}

// The options every client verb has: on the app, so that they may come before the verb, and on each
// client verb (after it, and in its --help); both fill the same ClientFlags.
void AddGlobalFlags(CLI::App& command, ClientFlags& flags) {
  // Not CLI11's envname: it would fill the one shared variable from every subcommand's option.
  command.add_option("--url", flags.url, "daemon URL (else $TENSEGRITY_URL)")->default_str(kDefaultUrl);
  command
      .add_option("--token-file", flags.token_file,
                  "bearer token file, - for stdin (else $TENSEGRITY_TOKEN, $TENSEGRITY_TOKEN_FILE, "
                  "data/tensegrity.token)")
      ->check(FileOrStdin());
  command
      .add_option("-o,--output", flags.output,
                  "output format: table (for people), json (the daemon's reply) or csv (the table's rows)")
      ->check(FormatCheck())
      ->default_str("table");
  command.add_flag("--json", flags.json, "the same as -o json (for scripts)");
  command
      .add_option("--seed-format", flags.seed_format,
                  "integer, or string: every seed of the output as a string of its digits (for jq 1.6 and "
                  "JavaScript, which round integers past 2^53)")
      ->check(CLI::IsMember({"integer", "string"}))
      ->default_str("integer");
}

// A client verb's options (AddGlobalFlags), and its required positional id when `id_help` is not empty.
void AddClientFlags(CLI::App& command, Args& args, const std::string& id_help) {
  AddGlobalFlags(command, args.client);
  if (!id_help.empty()) command.add_option("id", args.id, id_help)->required()->check(IdCheck());
}

void AddEvalOptions(CLI::App& command, Args& args) { AddLocalFlags(command, args.local, false); }

// A policy file's options, or --policy-id of a stored policy with the daemon's --url and --token-file.
void AddTrajectoryOptions(CLI::App& command, Args& args) {
  CLI::Option* policy = AddLocalFlags(command, args.local, true);
  policy->required(false);
  CLI::Option* remote =
      command
          .add_option("--policy-id,--id", args.policy_id, "a stored policy's id (simulated by the daemon)")
          ->check(IdCheck());
  remote->excludes(policy)->excludes("--robot");
  command.add_option("--url", args.client.url, "daemon URL, with --policy-id (else $TENSEGRITY_URL)")
      ->default_str(kDefaultUrl)
      ->needs(remote);
  command
      .add_option("--token-file", args.client.token_file, "bearer token file (- for stdin), with --policy-id")
      ->check(FileOrStdin())
      ->needs(remote);
}

void AddOptimizeOptions(CLI::App& command, Args& args) {
  command.add_option("--spec", args.spec_path, "job spec JSON file (- for stdin)")->required();
  command.add_option("--threads", args.threads, "evaluation threads (0: all cores)")
      ->check(CLI::Range(0, 4096));
  command.add_flag("--quiet", args.quiet, "no progress bar");
}

void AddSpecOptions(CLI::App& command, Args& args) {
  command.add_option(
      "block", args.spec_block,
      "one block: job, condition, obstacles, terrain, episode, robot, algorithm, budget, evaluate, policy "
      "(default: all)");
  command.add_flag("--markdown", args.spec_markdown, "markdown tables (as in docs/jobs.md)")->group("");
}

void AddBenchOptions(CLI::App& command, Args& args) {
  command.footer(bench::kBenchDescription);
  command.add_flag("--quick", args.bench.quick, "short episodes and single runs: a smoke run, not figures");
  command.add_option("--threads", args.bench.threads, "workers of the batch benchmark")
      ->check(CLI::Range(1, 4096));
}

void AddSubmitOptions(CLI::App& command, Args& args) {
  command.add_option("--spec", args.spec_path, "job spec JSON file (- for stdin)")->required();
  command.add_flag("--wait", args.submit_wait, "wait for the job to end, with a progress bar, then print it");
  command.add_flag("--quiet", args.quiet, "with --wait: no progress bar");
  command
      .add_flag("--dry-run", args.dry_run,
                "validate the spec and print what the job would cost (episodes, physics steps, core and "
                "wall time on the daemon); create nothing")
      ->excludes("--wait");
  command.footer("The fields of a job spec, with their ranges and defaults: tensegrity spec [BLOCK].");
}

void AddQuietOption(CLI::App& command, Args& args) {
  command.add_flag("--quiet", args.quiet, "no progress bar");
}

// A listing's page size, and --all to follow the pages.
void AddLimitOption(CLI::App& command, Args& args) {
  command.add_option("--limit", args.limit, "page size")->check(CLI::Range(1, 1000));
  command.add_flag("--all", args.all, "every page, --limit items at a time");
}

void AddJobsOptions(CLI::App& command, Args& args) {
  command.add_option("--status", args.status_filter, "only jobs in these states (comma-separated)");
  AddLimitOption(command, args);
}

void AddPoliciesOptions(CLI::App& command, Args& args) {
  command.add_option("--job", args.job_filter, "only the policy of this job")->check(IdCheck());
  AddLimitOption(command, args);
}

void AddExtendOptions(CLI::App& command, Args& args) {
  CLI::Option* generations =
      command.add_option("--generations", args.extend_generations, "generations to add")
          ->check(CLI::PositiveNumber);
  CLI::Option* evaluations =
      command.add_option("--evaluations", args.extend_evaluations, "evaluations to add")
          ->check(CLI::PositiveNumber);
  generations->excludes(evaluations)->default_str("");
  evaluations->default_str("");
}

void AddHistoryOptions(CLI::App& command, Args& args) {
  command.add_flag("--csv", args.history_csv,
                   "the same as -o csv: the daemon's CSV (every column, exact numbers)");
}

void AddEventsOptions(CLI::App& command, Args& args) {
  command.add_option("--after", args.events_after, "only events after this event id")
      ->check(CLI::NonNegativeNumber);
  AddLimitOption(command, args);
}

void AddEvaluateOptions(CLI::App& command, Args& args) {
  command.add_option("--condition", args.evaluate_condition,
                     "condition JSON or shorthand (default: the policy's; with --sweep, the base)");
  command.add_option("--episode", args.evaluate_episode, "episode JSON (default: the policy's)");
  CLI::Option* seeds =
      command.add_option("--seeds", args.evaluate_seeds, "evaluation seeds (default: 0)")->delimiter(',');
  CLI::Option* count = command.add_option("--count", args.evaluate_count, "N seeds: --seed, --seed + 1, ...")
                           ->check(CLI::PositiveNumber)
                           ->default_str("");
  command.add_option("--seed", args.evaluate_first_seed, "with --count: the first seed")->needs(count);
  seeds->excludes(count);
  command.add_option(
      "--sweep", args.evaluate_sweeps,
      "a sweep field and its levels, repeatable: FIELD=V1,V2,... for FIELD one of " +
          base::Join(jobs::SweepFieldNames()) +
          " (e.g. noise=0,0.1,0.5, obstacles=0.6,1.2 as densities, terrain=0.1,0.3 as RMS heights, "
          "broken_cable=each or =3,7)");
  command.add_flag("--wait", args.evaluate_wait, "wait for the job, then print its levels");
}

void AddTestOptions(CLI::App& command, Args& args) {
  command.add_option("--seeds", args.test_seeds, "test seeds (default: its job's test block, else 10)")
      ->check(CLI::Range(1, 100));
  command
      .add_option("--start-jitter-m", args.test_start_jitter_m,
                  "the test condition's start jitter [m] (default: its job's, else 0.05)")
      ->check(CLI::Range(0.0, 5.0));
}

void AddExperimentCreateOptions(CLI::App& command, Args& args) {
  command
      .add_option("--spec", args.spec_path, "experiment request JSON file, - for stdin (docs/experiments.md)")
      ->required();
}

void AddExportOptions(CLI::App& command, Args& args) {
  command
      .add_option("--table", args.export_table,
                  "curves (one row per arm, run, generation), runs or comparisons (one row per pair of arms)")
      ->check(CLI::IsMember(
          std::vector<std::string>(jobs::kExperimentCsvTables.begin(), jobs::kExperimentCsvTables.end())));
  command.add_option("--output-file", args.export_file, "write to this file (default: stdout)");
}

void AddCompletionOptions(CLI::App& command, Args& args) {
  command.add_option("shell", args.shell, "bash, zsh or fish")
      ->required()
      ->check(CLI::IsMember(std::vector<std::string>(std::begin(clients::kCompletionShells),
                                                     std::end(clients::kCompletionShells))));
  command.footer(
      "bash: source <(tensegrity completion bash); zsh: source <(tensegrity completion zsh); fish: "
      "tensegrity completion fish | source");
}

void AddBackupOptions(CLI::App& command, Args& args) {
  command.add_option("file", args.backup_file, "the new file, on the daemon's machine (made absolute here)")
      ->required();
}

// ---- what the client verbs send -------------------------------------------------------------------

// submit, experiment create: the --spec file's JSON.
base::Result<Request> SpecFileBody(const Call& call) {
  const std::string& path = call.args.spec_path;
  BASE_TRY(spec, ReadJsonFile(path, "--spec " + path));
  return Request{.body = spec->dump()};
}

// submit: the --spec file's JSON, with ?dry_run=true for --dry-run.
base::Result<Request> SubmitBody(const Call& call) {
  BASE_TRY(request, SpecFileBody(call));
  if (call.args.dry_run) request->raw_query = "dry_run=true";
  return request;
}

// trajectory --policy-id: the options given, as query parameters.
base::Result<Request> TrajectoryQuery(const Call& call) {
  const LocalFlags& flags = call.args.local;
  Request request;
  if (call.command.count("--fps") > 0) request.query.emplace_back("fps", nlohmann::json(flags.fps).dump());
  if (call.command.count("--seed") > 0) request.query.emplace_back("seed", std::to_string(flags.seed));
  if (!flags.condition.empty()) request.query.emplace_back("condition", flags.condition);
  if (!flags.episode.empty()) request.query.emplace_back("episode", flags.episode);
  if (flags.csv) request.query.emplace_back("format", "csv");
  return request;
}

base::Result<Request> JobsQuery(const Call& call) {
  Request request{.query = {{"limit", std::to_string(call.args.limit)}}};
  if (!call.args.status_filter.empty()) request.query.emplace_back("status", call.args.status_filter);
  return request;
}

base::Result<Request> PoliciesQuery(const Call& call) {
  Request request{.query = {{"limit", std::to_string(call.args.limit)}}};
  if (!call.args.job_filter.empty()) request.query.emplace_back("job_id", call.args.job_filter);
  return request;
}

base::Result<Request> ExtendBody(const Call& call) {
  const bool generations = call.command.count("--generations") > 0;
  if (!generations && call.command.count("--evaluations") == 0) {
    return Usage("extend: give --generations N or --evaluations N");
  }
  const nlohmann::json body = generations ? nlohmann::json{{"generations", call.args.extend_generations}}
                                          : nlohmann::json{{"evaluations", call.args.extend_evaluations}};
  return Request{.body = body.dump()};
}

base::Result<Request> EventsQuery(const Call& call) {
  return Request{.query = {{"after", std::to_string(call.args.events_after)},
                           {"limit", std::to_string(call.args.limit)}}};
}

base::Result<Request> EvaluateBody(const Call& call) {
  const Args& args = call.args;
  nlohmann::json body = nlohmann::json::object();
  if (!args.evaluate_condition.empty()) {
    BASE_TRY(condition, JsonOrString(args.evaluate_condition, "--condition"));
    body["condition"] = *condition;
  }
  if (!args.evaluate_episode.empty()) {
    BASE_TRY(episode, ParseJsonText(args.evaluate_episode, "--episode"));
    body["episode"] = *episode;
  }
  if (!args.evaluate_seeds.empty()) body["seeds"] = args.evaluate_seeds;
  if (call.command.count("--count") > 0) {
    body["count"] = args.evaluate_count;
    if (call.command.count("--seed") > 0) body["seed"] = args.evaluate_first_seed;
  }
  if (!args.evaluate_sweeps.empty()) {
    BASE_TRY(sweep, SweepBody(args.evaluate_sweeps));
    body["sweep"] = *sweep;
  }
  return Request{.body = body.dump()};
}

base::Result<Request> TestBody(const Call& call) {
  nlohmann::json body = nlohmann::json::object();
  if (call.command.count("--seeds") > 0) body["seeds"] = call.args.test_seeds;
  if (call.command.count("--start-jitter-m") > 0) body["start_jitter_m"] = call.args.test_start_jitter_m;
  return Request{.body = body.dump()};
}

base::Result<Request> ExportQuery(const Call& call) {
  return Request{.raw_query = "format=csv&table=" + call.args.export_table};
}

base::Result<Request> ExperimentsQuery(const Call& call) {
  return Request{.query = {{"limit", std::to_string(call.args.limit)}}};
}

// backup: the file as an absolute path (the daemon wants one; a relative one is taken from this
// shell's folder).
base::Result<Request> BackupBody(const Call& call) {
  const std::string path = std::filesystem::absolute(call.args.backup_file).lexically_normal().string();
  return Request{
      .body = nlohmann::json{{"path", path}}.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)};
}

// ---- how the verbs run ----------------------------------------------------------------------------

// The reply of a client verb, printed in its view.
int Show(const Call& call, const server::ClientResponse& response) {
  return PrintReply(response, call.daemon->flags, call.verb.view);
}

// A client verb that is one call of its route.
int RunRoute(const Call& call) {
  const auto sent = Send(call);
  return sent ? Show(call, *sent) : UsageFailure(sent.error());
}

// A number printed with printf's `format` ("%.3g"): the CLI's figures.
std::string Printed(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

// A duration for people: "42.0 s", "3 min 20 s", "5 h 7 min", "2 d 3 h".
std::string HumanDuration(double seconds) {
  const auto whole = static_cast<int64_t>(std::llround(seconds));
  if (seconds < 60) return Printed("%.1f s", seconds);
  if (whole < 3600) return std::to_string(whole / 60) + " min " + std::to_string(whole % 60) + " s";
  if (whole < 86400) return std::to_string(whole / 3600) + " h " + std::to_string(whole % 3600 / 60) + " min";
  return std::to_string(whole / 86400) + " d " + std::to_string(whole % 86400 / 3600) + " h";
}

// submit --dry-run: the estimate of a dry run (POST /v1/jobs?dry_run=true) for people.
void PrintEstimate(const nlohmann::json& reply) {
  const nlohmann::json& e = reply.at("estimate");
  const auto count = [&](const char* key) { return std::to_string(e.at(key).get<int64_t>()); };
  const auto number = [&](const char* key) { return e.at(key).get<double>(); };
  const bool exact = e.at("exact").get<bool>();
  const std::string reevaluations =
      exact ? count("reevaluation_episodes_max")
            : count("reevaluation_episodes_min") + "-" + count("reevaluation_episodes_max");
  const int64_t slots = e.at("slots").get<int64_t>();
  std::cout << "dry run: the spec is valid; nothing was created\n"
            << "generations    " << count("generations") << "\n"
            << "episodes       " << (exact ? "" : "at most ") << count("episodes") << " ("
            << count("training_episodes") << " training, " << reevaluations << " re-evaluation, "
            << count("test_episodes") << " test)\n"
            << "physics steps  " << Printed("%.3g", number("physics_steps")) << " ("
            << count("steps_per_episode") << " per episode; settles "
            << (e.at("settles_shared").get<bool>() ? "shared" : "one per seed") << "; the job limit counts "
            << Printed("%.3g", number("limit_steps")) << " of 1e11)\n"
            << "core time      " << HumanDuration(number("core_seconds")) << " ("
            << Printed("%.3g", number("core_seconds") / 3600) << " core-hours at "
            << Printed("%.2f", 1e6 * number("core_s_per_step")) << " us a step, measured on the daemon)\n"
            << "wall time      " << HumanDuration(number("wall_seconds")) << " on " << slots
            << " evaluation slot" << (slots == 1 ? "" : "s")
            << (e.at("ranks").get<int64_t>() > 1 ? " (" + count("ranks") + " MPI ranks)" : "") << "\n"
            << "(--json: the reply, with the spec and every default filled in)\n";
}

// trajectory: of a policy file here, or (--policy-id) of a stored policy on the daemon.
int RunTrajectory(const Call& call) {
  if (call.command.count("--policy-id") == 0) {
    if (call.command.count("--policy") == 0)
      return UsageFailure(Usage("trajectory: give --policy FILE or --policy-id ID"));
    return RunLocalTrajectory(call.args.local);
  }
  auto daemon = Connect(call.args.client);
  if (!daemon) return UsageFailure(daemon.error());
  const auto sent = Send({call.verb, call.args, call.command, &*daemon}, call.args.policy_id);
  if (!sent) return UsageFailure(sent.error());
  const server::ClientResponse& response = *sent;
  if (!Succeeded(response)) return PrintFailure(response, daemon->flags.url);
  std::cout << response.body << (response.body.ends_with('\n') ? "" : "\n");
  return 0;
}

int RunBench(const Call& call) { return bench::RunBench(call.args.bench); }

int RunWait(const Call& call) {
  return WaitForJob(*call.daemon, Expand(call.verb.path, call.args.id), call.args.quiet);
}

// history: every page, as one table, one JSON reply or the daemon's CSV (-o csv, --csv).
int RunHistory(const Call& call) {
  const bool csv = call.args.history_csv || call.daemon->flags.format == Format::kCsv;
  const server::ClientResponse history =
      WholeHistory(call.daemon->client, Expand(call.verb.path, call.args.id), csv);
  return PrintReply(history, call.daemon->flags, csv ? View::kRaw : View::kHistory);
}

// submit: creates the job; with --wait, waits for it as `wait` does (progress line, then the job; exit 1
// unless it completed); with --dry-run, prints the estimate (-o json: the reply as it is).
int RunSubmit(const Call& call) {
  const auto sent = Send(call);
  if (!sent) return UsageFailure(sent.error());
  const server::ClientResponse& created = *sent;
  if (call.args.dry_run) {
    const nlohmann::json reply = ReplyJson(created.body);
    if (call.daemon->flags.format != Format::kTable || !Succeeded(created) || reply.is_discarded() ||
        !reply.contains("estimate")) {
      return Show(call, created);
    }
    PrintEstimate(reply);
    return 0;
  }
  if (!call.args.submit_wait || !Succeeded(created)) return Show(call, created);
  const nlohmann::json job = ReplyJson(created.body);
  if (!Field(job, "id").is_string()) return PrintBadReply(created);
  return WaitForJob(*call.daemon, Expand(kJobPath, job.at("id").get<std::string>()), call.args.quiet);
}

// completion SHELL: the completion script of the app's verbs.
int RunCompletion(const Call& call) {
  std::cout << clients::CompletionScript(*call.command.get_parent(), call.args.shell, FormatNames(" "));
  return 0;
}

// man: the man page of the app's verbs.
int RunMan(const Call& call) {
  std::cout << clients::ManPage(*call.command.get_parent(), std::string("tensegrity ") + TENSEGRITY_VERSION);
  return 0;
}

// evaluate: creates the evaluation job; with --wait, waits for it and prints its levels.
int RunEvaluate(const Call& call) {
  const auto sent = Send(call);
  if (!sent) return UsageFailure(sent.error());
  const server::ClientResponse& created = *sent;
  if (!call.args.evaluate_wait || !Succeeded(created)) return Show(call, created);
  const nlohmann::json job = ReplyJson(created.body);
  if (job.is_discarded() || !job.contains("id")) return Show(call, created);
  return WaitForJob(*call.daemon, Expand(kJobPath, job.at("id").get<std::string>()), true);
}

// experiment export: the CSV on stdout, or in --output-file.
int RunExport(const Call& call) {
  const auto sent = Send(call);
  if (!sent) return UsageFailure(sent.error());
  const server::ClientResponse& response = *sent;
  if (!Succeeded(response)) return PrintFailure(response, call.daemon->flags.url);
  const std::string& output = call.args.export_file;
  if (output.empty()) {
    std::cout << response.body;
    return 0;
  }
  std::ofstream out(output, std::ios::binary);
  out << response.body;
  if (!out.flush()) return UsageFailure(Usage("cannot write '" + output + "'"));
  return 0;
}

// ---- the verb table -------------------------------------------------------------------------------

// Every verb of the CLI, in the order of the help: what it is called and does, its options, the daemon
// route a client verb calls, and how it runs (a client verb without `run` is one call of its route,
// printed in `view`).
// clang-format off
std::vector<Verb> VerbTable() {
  using enum VerbKind;
  using enum View;
  return {
    // Local verbs: no daemon (trajectory --policy-id asks one).
    {.name = "eval", .help = "simulate a policy locally and print its evaluation",
     .kind = kLocal, .add = AddEvalOptions, .run = RunEval},
    {.name = "trajectory",
     .help = "print the frames of a policy's episode: of a file (--policy), or of a stored policy on the "
             "daemon (--policy-id, with --url and --token-file)",
     .kind = kLocal, .add = AddTrajectoryOptions,
     .method = "GET", .path = "/v1/policies/{id}/trajectory", .request = TrajectoryQuery,
     .run = RunTrajectory},
    {.name = "optimize", .help = "run a job locally in the foreground",
     .kind = kLocal, .add = AddOptimizeOptions, .run = RunOptimize},
    {.name = "spec",
     .help = "print the field reference of job spec files: every field's type, unit, range, default",
     .kind = kLocal, .add = AddSpecOptions, .run = RunSpec},
    {.name = "bench", .help = "measure the simulator's and the optimisers' speed (JSON)",
     .kind = kLocal, .add = AddBenchOptions, .run = RunBench},
    {.name = "completion", .help = "print a shell completion script of these verbs (bash, zsh or fish)",
     .kind = kLocal, .add = AddCompletionOptions, .run = RunCompletion},
    {.name = "man", .help = "print the man page of these verbs (roff: tensegrity man | man -l -)",
     .kind = kLocal, .run = RunMan},
    // Jobs and policies.
    {.name = "submit", .help = "submit a job spec; with --wait, wait for it as wait does; with --dry-run, print its cost",
     .kind = kClient, .add = AddSubmitOptions, .method = "POST", .path = "/v1/jobs", .request = SubmitBody,
     .run = RunSubmit, .view = kJob},
    {.name = "status", .help = "show a job", .kind = kClient, .id_help = "job id",
     .method = "GET", .path = kJobPath, .view = kJob},
    {.name = "wait", .help = "wait for a job to end, with a progress bar", .kind = kClient,
     .id_help = "job id", .add = AddQuietOption, .method = "GET", .path = kJobPath, .run = RunWait,
     .view = kJob},
    {.name = "jobs", .help = "list jobs", .kind = kClient, .add = AddJobsOptions,
     .method = "GET", .path = "/v1/jobs", .request = JobsQuery, .run = RunList, .view = kJobs},
    {.name = "best", .help = "print a job's best policy (JSON, ready for eval --policy)", .kind = kClient,
     .id_help = "job id", .method = "GET", .path = "/v1/jobs/{id}/best", .view = kJson},
    {.name = "policies", .help = "list policies", .kind = kClient, .add = AddPoliciesOptions,
     .method = "GET", .path = "/v1/policies", .request = PoliciesQuery, .run = RunList, .view = kPolicies},
    {.name = "pause", .help = "pause a job", .kind = kClient, .id_help = "job id",
     .method = "POST", .path = "/v1/jobs/{id}/pause", .view = kJob},
    {.name = "resume", .help = "resume a paused job", .kind = kClient, .id_help = "job id",
     .method = "POST", .path = "/v1/jobs/{id}/resume", .view = kJob},
    {.name = "cancel", .help = "cancel a job", .kind = kClient, .id_help = "job id",
     .method = "POST", .path = "/v1/jobs/{id}/cancel", .view = kJob},
    {.name = "extend", .help = "add generations or evaluations to a job's budget (re-queues a completed job)",
     .kind = kClient, .id_help = "job id", .add = AddExtendOptions,
     .method = "POST", .path = "/v1/jobs/{id}/extend", .request = ExtendBody, .view = kJob},
    {.name = "delete", .help = "delete a job that is not running", .kind = kClient, .id_help = "job id",
     .method = "DELETE", .path = kJobPath, .view = kDeleted},
    {.name = "history", .help = "a job's per-generation statistics", .kind = kClient, .id_help = "job id",
     .add = AddHistoryOptions, .method = "GET", .path = "/v1/jobs/{id}/history", .run = RunHistory,
     .view = kHistory},
    {.name = "events", .help = "a job's event log: its creation, state changes, extensions", .kind = kClient,
     .id_help = "job id", .add = AddEventsOptions,
     .method = "GET", .path = "/v1/jobs/{id}/events", .request = EventsQuery, .run = RunList, .view = kEvents},
    {.name = "population", .help = "print a job's current population(s) (JSON)", .kind = kClient,
     .id_help = "job id", .method = "GET", .path = "/v1/jobs/{id}/population", .view = kJson},
    {.name = "evaluate",
     .help = "evaluate a stored policy on the daemon (an evaluation job, optionally a sweep)",
     .kind = kClient, .id_help = "policy id", .add = AddEvaluateOptions,
     .method = "POST", .path = "/v1/policies/{id}/evaluate", .request = EvaluateBody, .run = RunEvaluate,
     .view = kJob},
    {.name = "test", .help = "a stored policy's held-out test: the stored one, else computed on the daemon",
     .kind = kClient, .id_help = "policy id", .add = AddTestOptions,
     .method = "POST", .path = "/v1/policies/{id}/test", .request = TestBody, .view = kJson},
    // Experiments.
    {.name = "experiment", .help = "an experiment: arms x runs of jobs, with statistics", .kind = kGroup},
    {.group = "experiment", .name = "create", .help = "submit an experiment request", .kind = kClient,
     .add = AddExperimentCreateOptions,
     .method = "POST", .path = "/v1/experiments", .request = SpecFileBody, .view = kExperiment},
    {.group = "experiment", .name = "status", .help = "an experiment's arms and comparisons tables",
     .kind = kClient, .id_help = "experiment id",
     .method = "GET", .path = kExperimentPath, .view = kExperiment},
    {.group = "experiment", .name = "wait",
     .help = "wait for every job of an experiment to end, with a progress bar", .kind = kClient,
     .id_help = "experiment id", .add = AddQuietOption,
     .method = "GET", .path = kExperimentPath, .run = RunExperimentWait, .view = kExperiment},
    {.group = "experiment", .name = "export",
     .help = "an experiment's tidy CSV (curves, runs, comparisons or test_comparisons)", .kind = kClient,
     .id_help = "experiment id", .add = AddExportOptions,
     .method = "GET", .path = kExperimentPath, .request = ExportQuery, .run = RunExport, .view = kRaw},
    {.group = "experiment", .name = "pause", .help = "pause every queued or running job of an experiment",
     .kind = kClient, .id_help = "experiment id",
     .method = "POST", .path = "/v1/experiments/{id}/pause", .view = kExperiment},
    {.group = "experiment", .name = "resume", .help = "resume an experiment's paused jobs", .kind = kClient,
     .id_help = "experiment id", .method = "POST", .path = "/v1/experiments/{id}/resume", .view = kExperiment},
    {.group = "experiment", .name = "cancel", .help = "cancel an experiment's unfinished jobs", .kind = kClient,
     .id_help = "experiment id", .method = "POST", .path = "/v1/experiments/{id}/cancel", .view = kExperiment},
    {.group = "experiment", .name = "delete", .help = "delete an experiment and its jobs (none may be running)",
     .kind = kClient, .id_help = "experiment id",
     .method = "DELETE", .path = kExperimentPath, .view = kDeleted},
    {.name = "experiments", .help = "list experiments", .kind = kClient, .add = AddLimitOption,
     .method = "GET", .path = "/v1/experiments", .request = ExperimentsQuery, .run = RunList,
     .view = kExperiments},
    // The database.
    {.name = "backup", .help = "write a consistent copy of the daemon's database to a new .db file",
     .kind = kClient, .add = AddBackupOptions,
     .method = "POST", .path = "/v1/backup", .request = BackupBody, .view = kJson},
  };
}
// clang-format on

// Adds each verb to `app` (below its group, if it has one) in table order: a client verb's --url,
// --token-file, --json and id, then the verb's own options. Returns the verbs' subcommands, row for row.
std::vector<CLI::App*> AddVerbs(CLI::App& app, std::span<const Verb> verbs, Args& args) {
  std::vector<CLI::App*> commands;
  for (const Verb& verb : verbs) {
    CLI::App& parent = std::string_view(verb.group).empty() ? app : *app.get_subcommand(verb.group);
    CLI::App* command = parent.add_subcommand(verb.name, verb.help);
    if (verb.kind == VerbKind::kGroup) command->require_subcommand(1);
    if (verb.kind == VerbKind::kClient) AddClientFlags(*command, args, verb.id_help);
    if (verb.add != nullptr) verb.add(*command, args);
    commands.push_back(command);
  }
  return commands;
}

// The output format of --json and -o (-o json and --json agree; -o csv or table with --json is a usage
// error).
base::Result<Format> ResolveFormat(const ClientFlags& flags) {
  Format format = Format::kTable;
  for (const auto& [name, value] : kFormats) {
    if (flags.output == name) format = value;
  }
  if (flags.json && !flags.output.empty() && format != Format::kJson)
    return Usage("--json and -o " + flags.output + " disagree: give one");
  return flags.json ? Format::kJson : format;
}

// The app's own options (AddGlobalFlags) given before a local verb: a usage error unless the verb has the
// option too (trajectory --policy-id has --url and --token-file); nullopt when there is none.
std::optional<base::Error> GlobalFlagsError(const CLI::App& app, const Verb& verb, const CLI::App& command) {
  if (verb.kind != VerbKind::kLocal) return std::nullopt;
  for (const CLI::Option* option : app.get_options()) {
    if (option->get_positional() || option->count() == 0 || option == app.get_help_ptr() ||
        option == app.get_version_ptr())
      continue;
    if (command.get_option_no_throw(option->get_name()) == nullptr)
      return Usage(option->get_name() + " is for the client verbs; " + verb.name + " runs here");
  }
  return std::nullopt;
}

// Runs the chosen verb: a client verb once its format is known and its daemon connected.
int RunVerb(const Verb& verb, const CLI::App& command, Args& args) {
  const auto run = verb.run != nullptr ? verb.run : RunRoute;
  if (verb.kind == VerbKind::kLocal) return run({verb, args, command});
  const auto format = ResolveFormat(args.client);
  if (!format) return UsageFailure(format.error());
  args.client.format = *format;
  if (!Supports(verb.view, *format)) {
    return UsageFailure(Usage(std::string(verb.name) + " prints " +
                              (verb.view == View::kRaw ? "CSV: -o csv" : "JSON: -o json") + ", not -o " +
                              args.client.output));
  }
  auto daemon = Connect(args.client);
  if (!daemon) return UsageFailure(daemon.error());
  return run({verb, args, command, &*daemon});
}

// The error of a verb or option a group does not know (`tensegrity frobnicate`, `tensegrity experiment
// frob`, `tensegrity --bogus`), which CLI11 would only call a missing subcommand; nullopt for any other
// parse error.
std::optional<base::Error> UnknownVerb(const CLI::App& app) {
  const CLI::App* level = &app;
  std::string path = "tensegrity";
  for (bool deeper = true; deeper;) {
    deeper = false;
    for (const CLI::App* sub : level->get_subcommands([](const CLI::App*) { return true; })) {
      if (!sub->parsed()) continue;
      path += " " + sub->get_name();
      level = sub;
      deeper = true;
      break;
    }
  }
  const std::vector<std::string> remaining = level->remaining();
  if (level->get_subcommands([](const CLI::App*) { return true; }).empty() || remaining.empty())
    return std::nullopt;
  const std::string what = remaining.front().starts_with('-') ? "option" : "verb";
  return Usage("unknown " + what + " '" + remaining.front() + "' (" + path + " --help lists them)");
}

}  // namespace

int main(int argc, char** argv) {
  // The app: its version and footer, then every verb of the table with its options.
  CLI::App app{"tensegrity: simulate, optimise and manage tensegrity gaits"};
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", std::string("tensegrity ") + TENSEGRITY_VERSION);
  app.require_subcommand(1);
  app.footer(
      "Client verbs talk to the tensegrityd at --url ($TENSEGRITY_URL, default http://127.0.0.1:8080) with "
      "the token of --token-file, else $TENSEGRITY_TOKEN, else $TENSEGRITY_TOKEN_FILE, else "
      "data/tensegrity.token (loopback URLs only). Exit codes: 0 success, 1 the daemon refused or the job "
      "did not complete, 2 usage or input error, 3 no daemon answered.\n");
  Args args;
  AddGlobalFlags(app, args.client);
  const std::vector<Verb> verbs = VerbTable();
  const std::vector<CLI::App*> commands = AddVerbs(app, verbs, args);

  // --help and --version exit 0 here, a usage error 2.
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (const auto unknown = UnknownVerb(app)) return UsageFailure(*unknown);
    const int code = app.exit(e);
    return code == 0 ? 0 : kUsageError;
  }
  // The one verb given (below its group, for experiment create, ...).
  for (size_t i = 0; i < verbs.size(); ++i) {
    if (verbs[i].kind == VerbKind::kGroup || !commands[i]->parsed()) continue;
    if (const auto error = GlobalFlagsError(app, verbs[i], *commands[i])) return UsageFailure(*error);
    return RunVerb(verbs[i], *commands[i], args);
  }
  return kUsageError;
}
