// tensegrity: the command-line client (DESIGN.md §13). Local verbs simulate without a daemon (eval,
// trajectory, optimize, bench); the others talk to a tensegrityd at --url.
#include <arpa/inet.h>
#include <netinet/in.h>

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
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "base/json.h"
#include "bench/bench.h"
#include "jobs/experiment.h"
#include "jobs/job.h"
#include "jobs/spec.h"
#include "server/client.h"
#include "sim/condition.h"
#include "sim/evaluate.h"
#include "sim/policy.h"
#include "sim/robot.h"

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

// A file or flag value `what` as JSON (base::ParseJson): a usage error (exit 2) when it is not JSON or
// nests deeper than base::kMaxJsonDepth levels.
nlohmann::json ParseJsonText(const std::string& text, const std::string& what) {
  auto parsed = base::ParseJson(text);
  if (!parsed) throw UsageError{what + " " + parsed.error().message};
  return std::move(parsed).value();
}

// A flag value `what` that is JSON, or a bare string (condition shorthands such as noise:0.1); JSON nested
// deeper than base::kMaxJsonDepth levels is a usage error.
nlohmann::json JsonOrString(const std::string& text, const std::string& what) {
  auto parsed = base::ParseJson(text);
  if (parsed) return std::move(parsed).value();
  if (parsed.error().kind == base::JsonError::Kind::kTooDeep) {
    throw UsageError{what + " " + parsed.error().message};
  }
  return text;
}

// A reply of the daemon as JSON (base::ParseJson), or a discarded value when it does not read.
nlohmann::json ReplyJson(const std::string& body) {
  auto parsed = base::ParseJson(body);
  return parsed ? std::move(parsed).value() : nlohmann::json(nlohmann::json::value_t::discarded);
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
  bool csv = false;  // trajectory: one row per frame (sim::TrajectoryCsv)
};

// Returns the --policy option (required unless the caller says otherwise).
CLI::Option* AddLocalFlags(CLI::App& command, LocalFlags& flags, bool with_fps) {
  CLI::Option* policy =
      command.add_option("--policy", flags.policy_path, "policy JSON file (cables and/or genome)")
          ->required();
  command.add_option("--condition", flags.condition, "condition JSON or shorthand (default: the policy's)");
  command.add_option("--episode", flags.episode, "episode JSON (default: the policy's, else DESIGN.md §6)");
  command.add_option("--robot", flags.robot, "robot JSON (default: the policy's, else DESIGN.md §4)");
  command.add_option("--seed", flags.seed, "evaluation seed (noise and start jitter)");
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
  sim::Policy policy;
};

LocalRun LoadLocalRun(const LocalFlags& flags) {
  const nlohmann::json file = jobs::PolicyFileInTodaysTerms(
      ParseJsonText(ReadFile(flags.policy_path), "--policy " + flags.policy_path));
  if (!file.is_object()) throw UsageError{"--policy " + flags.policy_path + ": must hold a JSON object"};
  auto block = [&](const std::string& flag_value, const std::string& key, const std::string& flag) {
    if (!flag_value.empty()) return std::make_pair(JsonOrString(flag_value, flag), flag);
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
  if (flags.csv) {
    std::cout << sim::TrajectoryCsv(trajectory);
  } else {
    std::cout << sim::ToJson(trajectory).dump() << "\n";
  }
  return 0;
}

// The sweep block of `evaluate --sweep FIELD=V1,V2,...` (repeatable): each value JSON if it parses (a
// number), else the string (broken_cable=each); the daemon names a bad field or value.
nlohmann::json SweepBody(const std::vector<std::string>& flags) {
  nlohmann::json sweep = nlohmann::json::object();
  for (const std::string& flag : flags) {
    const size_t equals = flag.find('=');
    if (equals == std::string::npos || equals == 0 || equals + 1 == flag.size()) {
      throw UsageError{"--sweep " + flag +
                       ": must be FIELD=V1,V2,... (e.g. noise=0,0.1 or broken_cable=each)"};
    }
    const std::string field = flag.substr(0, equals);
    const std::string values = flag.substr(equals + 1);
    if (values == "each") {
      sweep[field] = "each";
      continue;
    }
    nlohmann::json list = nlohmann::json::array();
    std::stringstream stream(values);
    for (std::string value; std::getline(stream, value, ',');)
      list.push_back(JsonOrString(value, "--sweep " + field));
    sweep[field] = list;
  }
  return sweep;
}

// ---- progress bar ---------------------------------------------------------------------------------

// One line on stderr, redrawn in place: generation, evaluations, best and, while the job runs, the eta
// (a paused, cancelled or ended job has none that means anything).
void DrawProgress(int64_t generation, std::optional<int64_t> generations, int64_t evaluations,
                  std::optional<double> fraction, std::optional<double> best_m, std::optional<double> eta_s,
                  bool running) {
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
  std::fprintf(
      stderr, "\r%sgeneration %lld%s  evaluations %lld  best %s m%s   ", bar.c_str(),
      static_cast<long long>(generation), generations ? ("/" + std::to_string(*generations)).c_str() : "",
      static_cast<long long>(evaluations), best_m ? std::to_string(*best_m).c_str() : "-", eta.c_str());
  std::fflush(stderr);
}

// ---- optimize -------------------------------------------------------------------------------------

int RunOptimize(const std::string& spec_path, int threads, bool quiet) {
  const nlohmann::json spec_json = ParseJsonText(ReadFile(spec_path), "--spec " + spec_path);
  auto spec = jobs::ParseJobSpec(spec_json);
  if (!spec) {
    std::string message = "--spec " + spec_path + ": invalid job spec";
    for (const auto& e : spec.error().errors) message += "\n  " + e.field + ": " + e.message;
    if (spec.error().errors.empty()) message += ": " + spec.error().detail;
    throw UsageError{message};
  }
  const std::optional<int64_t> generations = spec->budget.generations;
  const auto limit = [](std::optional<int64_t> n) { return n ? std::optional<double>(*n) : std::nullopt; };
  auto result = jobs::RunJobLocally(*spec, threads, [&](const jobs::LocalProgress& p) {
    if (!quiet) {
      DrawProgress(p.generation, generations, p.evaluations,
                   store::BudgetFraction(p.generation, p.evaluations, limit(generations),
                                         limit(spec->budget.evaluations)),
                   p.best_so_far_m, p.eta_s, true);
    }
  });
  if (!quiet) std::fprintf(stderr, "\n");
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
constexpr const char* kDefaultUrl = "http://127.0.0.1:8080";

struct ClientFlags {
  std::string url;         // --url, else $TENSEGRITY_URL, else kDefaultUrl
  std::string token_file;  // --token-file; else Token() looks further (docs/cli.md, "The token")
  bool json = false;
};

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
std::string Token(const ClientFlags& flags) {
  std::string token;
  const char* env_token = std::getenv("TENSEGRITY_TOKEN");
  const char* env_file = std::getenv("TENSEGRITY_TOKEN_FILE");
  if (!flags.token_file.empty()) {
    token = ReadFile(flags.token_file);
  } else if (env_token != nullptr && *env_token != '\0') {
    token = env_token;
  } else if (env_file != nullptr && *env_file != '\0') {
    token = ReadFile(env_file);
  } else if (IsLoopbackUrl(flags.url) && std::filesystem::exists(kDefaultTokenFile)) {
    token = ReadFile(kDefaultTokenFile);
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
// 95 % CI, median) and how the policy moved and loaded its hardware (means; maxima of peak tension and
// motor speed).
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
         Cell(Field(level, "froude_number_mean"), true), Cell(Field(level, "rotation_rate_rpm_mean"), true),
         Cell(Field(level, "airborne_fraction_mean"), true), Cell(Field(level, "peak_tension_N_max"), true),
         Cell(Field(level, "peak_motor_speed_m_s_max"), true)});
  }
  std::cout << "\n";
  PrintTable({"level", "condition", "runs", "mean_m", "sd_m", "ci95_m", "median_m", "froude", "rpm",
              "airborne", "max_tension_N", "max_motor_m_s"},
             rows);
}

// A job in a few lines: what it is, where it stands, and the eta only while it runs.
void PrintJobSummary(const nlohmann::json& job) {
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
  for (const auto& [key, value] : lines) std::printf("%-15s %s\n", (key + ":").c_str(), value.c_str());
  PrintEvaluationLevels(Field(job, "levels"));
}

// ---- experiments (docs/experiments.md) ------------------------------------------------------------

// A statistic to four significant digits ("-" for null).
std::string Significant(const nlohmann::json& value) {
  if (!value.is_number()) return Cell(value);
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value.get<double>());
  return text;
}

// The arms table and the comparisons table of one measure of an experiment's summary (summary, or
// summary.test), under `title`.
void PrintExperimentMeasure(const nlohmann::json& block, const std::string& title) {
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
  std::cout << "\n" << title << ":\n";
  PrintTable({"arm", "completed", "n_eff", "mean_m", "sd_m", "ci95_m", "median_m", "q1_m", "q3_m"}, arms);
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

// Polls an experiment until every job has ended, with one progress line over all its jobs; then prints
// it. Exit 0 when every job completed.
int RunExperimentWait(server::ApiClient& client, const ClientFlags& flags, const std::string& id,
                      bool quiet) {
  const std::string path = "/v1/experiments/" + id;
  for (;;) {
    auto response = client.Get(path);
    if (!Succeeded(response)) return PrintFailure(response, flags.url);
    const nlohmann::json experiment = ReplyJson(response.body);
    if (!experiment.is_object()) return PrintBadReply(response);
    const std::string state = experiment.value("state", "");
    const nlohmann::json progress = Field(experiment, "progress");
    if (!quiet) {
      constexpr int kWidth = 24;
      const double fraction =
          Field(progress, "fraction").is_number() ? progress.at("fraction").get<double>() : 0.0;
      const int filled = static_cast<int>(kWidth * std::clamp(fraction, 0.0, 1.0));
      const nlohmann::json by_state = Field(progress, "by_state");
      std::fprintf(stderr, "\r[%s%s] %3.0f %%  jobs %s/%s completed  running %s  evaluations %s   ",
                   std::string(filled, '#').c_str(), std::string(kWidth - filled, ' ').c_str(),
                   100.0 * fraction, Cell(Field(progress, "completed")).c_str(),
                   Cell(Field(progress, "jobs")).c_str(),
                   by_state.is_object() ? std::to_string(by_state.value("running", 0)).c_str() : "0",
                   Cell(Field(progress, "evaluations")).c_str());
      std::fflush(stderr);
    }
    if (state == "completed" || state == "failed" || state == "cancelled") {
      if (!quiet) std::fprintf(stderr, "\n");
      if (flags.json) {
        std::cout << experiment.dump(2) << "\n";
      } else {
        PrintExperiment(experiment);
      }
      return state == "completed" ? 0 : kDaemonError;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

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

void PrintHuman(View view, const nlohmann::json& body, const std::string& raw) {
  switch (view) {
    case View::kJob:
      PrintJobSummary(body);
      return;
    case View::kJobs: {
      std::vector<std::vector<std::string>> rows;
      for (const auto& job : Field(body, "jobs")) {
        const nlohmann::json progress = Field(job, "progress");
        rows.push_back({Cell(Field(job, "id")), Cell(Field(job, "name")), Cell(Field(job, "state")),
                        Algorithm(job), Cell(Field(progress, "generation")),
                        Cell(Field(progress, "evaluations")), Cell(Field(progress, "best_fitness_m"), true),
                        Cell(Field(job, "updated_at"))});
      }
      PrintTable(
          {"id", "name", "state", "algorithm", "generation", "evaluations", "best_fitness_m", "updated_at"},
          rows);
      if (!Field(body, "next_page_token").is_null()) std::cout << "(more: raise --limit)\n";
      return;
    }
    case View::kPolicies: {
      std::vector<std::vector<std::string>> rows;
      for (const auto& policy : Field(body, "policies")) {
        rows.push_back({Cell(Field(policy, "id")), Cell(Field(policy, "job_id")),
                        Cell(Field(policy, "generation")), Cell(Field(policy, "fitness_m"), true),
                        Cell(Field(policy, "created_at"))});
      }
      PrintTable({"id", "job_id", "generation", "fitness_m", "created_at"}, rows);
      return;
    }
    case View::kHistory: {
      std::vector<std::vector<std::string>> rows;
      for (const auto& row : Field(body, "history")) {
        rows.push_back({Cell(Field(row, "generation")), Cell(Field(row, "evaluations")),
                        Cell(Field(row, "best_m"), true), Cell(Field(row, "best_so_far_m"), true),
                        Cell(Field(row, "best_so_far_froude_number"), true), Cell(Field(row, "mean_m"), true),
                        Cell(Field(row, "median_m"), true), Cell(Field(row, "worst_m"), true)});
      }
      PrintTable(
          {"generation", "evaluations", "best_m", "best_so_far_m", "froude", "mean_m", "median_m", "worst_m"},
          rows);
      return;
    }
    case View::kEvents: {
      std::vector<std::vector<std::string>> rows;
      for (const auto& event : Field(body, "events")) {
        rows.push_back({Cell(Field(event, "id")), Cell(Field(event, "at")), Cell(Field(event, "kind")),
                        Cell(Field(event, "message"))});
      }
      PrintTable({"id", "at", "kind", "message"}, rows);
      if (!Field(body, "next_after").is_null()) {
        std::cout << "(more: --after " << Cell(Field(body, "next_after")) << ")\n";
      }
      return;
    }
    case View::kDeleted:
      std::cout << "deleted\n";
      return;
    case View::kExperiment:
      PrintExperiment(body);
      return;
    case View::kExperiments: {
      std::vector<std::vector<std::string>> rows;
      for (const auto& e : Field(body, "experiments")) {
        rows.push_back({Cell(Field(e, "id")), Cell(Field(e, "name")), std::to_string(Field(e, "arms").size()),
                        Cell(Field(e, "runs")), Cell(Field(e, "jobs")), Cell(Field(e, "created_at"))});
      }
      PrintTable({"id", "name", "arms", "runs", "jobs", "created_at"}, rows);
      if (!Field(body, "next_page_token").is_null()) std::cout << "(more: raise --limit)\n";
      return;
    }
    case View::kJson:
      std::cout << body.dump(2) << "\n";
      return;
    case View::kRaw:
      std::cout << raw;
      return;
  }
}

// Prints a reply: for 2xx, the body on stdout (as JSON with --json, else in `view`; exit 0); otherwise
// the failure on stderr (exit 1 or 3).
int PrintReply(const server::ClientResponse& response, const ClientFlags& flags, View view) {
  if (!Succeeded(response)) return PrintFailure(response, flags.url);
  nlohmann::json body = ReplyJson(response.body);
  if (view == View::kRaw) {
    PrintHuman(view, body, response.body);
  } else if (body.is_discarded()) {
    std::cout << response.body << "\n";
  } else if (flags.json) {
    std::cout << body.dump(2) << "\n";
  } else {
    PrintHuman(view, body, response.body);
  }
  return 0;
}

// Job `job_path`'s whole history, page after page (the daemon sends at most kHistoryPageRows rows a
// page), as one reply: JSON {"job_id", "history", "next_after": null} or one CSV with one header row.
// A failed page is the reply.
server::ClientResponse WholeHistory(server::ApiClient& client, const std::string& job_path, bool csv) {
  constexpr int64_t kHistoryPageRows = 10000;
  server::ClientResponse whole;
  nlohmann::json rows = nlohmann::json::array();
  for (int64_t after = -1;;) {
    server::ClientResponse page =
        client.Get(job_path + "/history", {{"after", std::to_string(after)},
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

int RunWait(server::ApiClient& client, const ClientFlags& flags, const std::string& id, bool quiet) {
  const std::string path = "/v1/jobs/" + id;
  for (;;) {
    auto response = client.Get(path);
    if (!Succeeded(response)) return PrintFailure(response, flags.url);
    const nlohmann::json job = ReplyJson(response.body);
    if (!job.is_object()) return PrintBadReply(response);
    const std::string state = job.value("state", "");
    const nlohmann::json progress = Field(job, "progress");
    const nlohmann::json generations = Field(Field(Field(job, "spec"), "budget"), "generations");
    auto number = [&](const char* key) {
      return Field(progress, key).is_number() ? std::optional<double>(progress.at(key).get<double>())
                                              : std::nullopt;
    };
    if (!quiet) {
      DrawProgress(
          progress.value("generation", int64_t{0}),
          generations.is_number() ? std::optional<int64_t>(generations.get<int64_t>()) : std::nullopt,
          progress.value("evaluations", int64_t{0}), number("fraction"), number("best_fitness_m"),
          number("eta_s"), state == "running");
    }
    if (state == "completed" || state == "failed" || state == "cancelled") {
      if (!quiet) std::fprintf(stderr, "\n");
      PrintReply(response, flags, View::kJob);
      return state == "completed" ? 0 : kDaemonError;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

// `tensegrity spec [BLOCK]`: the field reference of the spec files, from the declarations the daemon
// validates with; --markdown prints the tables of docs/jobs.md.
int RunSpec(const std::string& block, bool markdown) {
  if (markdown && block == "life_cycle") {  // docs/jobs.md's table of the job states (store/records.h)
    std::cout << "| event | what | from | to |\n|---|---|---|---|\n";
    for (const store::JobEventRule& rule : store::JobEventRules()) {
      std::vector<std::string> from;
      for (store::JobState state : rule.from) from.emplace_back(store::ToString(state));
      std::cout << "| " << rule.name << " | " << rule.what << " | " << base::Join(from) << " | "
                << (rule.keeps_state ? "(unchanged)" : std::string(store::ToString(rule.to))) << " |\n";
    }
    return 0;
  }
  const std::vector<jobs::SpecBlock> blocks = jobs::JobSpecBlocks();
  std::string names;
  bool found = false;
  for (const jobs::SpecBlock& b : blocks) {
    names += (names.empty() ? "" : ", ") + b.name;
    if (!block.empty() && b.name != block) continue;
    found = true;
    if (markdown) {
      std::cout << base::MarkdownTable(b.rows);
    } else {
      std::cout << b.name << ": " << b.description << "\n" << base::TextTable(b.rows) << "\n";
    }
  }
  if (!found) throw UsageError{"spec: unknown block '" + block + "'; known: " + names};
  if (!markdown && block.empty()) std::cout << "Each algorithm's own fields: docs/algorithms.md.\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tensegrity: simulate, optimise and manage tensegrity gaits"};
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", std::string("tensegrity ") + TENSEGRITY_VERSION);
  app.require_subcommand(1);
  app.footer(
      "Client verbs talk to the tensegrityd at --url ($TENSEGRITY_URL, default http://127.0.0.1:8080) with "
      "the "
      "token of --token-file, else $TENSEGRITY_TOKEN, else $TENSEGRITY_TOKEN_FILE, else "
      "data/tensegrity.token "
      "(loopback URLs only). Exit codes: 0 success, 1 the daemon refused or the job "
      "did not complete, 2 usage or input error, 3 no daemon answered.\n");

  LocalFlags eval_flags;
  CLI::App* eval = app.add_subcommand("eval", "simulate a policy locally and print its evaluation");
  AddLocalFlags(*eval, eval_flags, false);
  LocalFlags trajectory_flags;
  CLI::App* trajectory = app.add_subcommand(
      "trajectory",
      "print the frames of a policy's episode: of a file (--policy), or of a stored policy on "
      "the daemon (--policy-id, with --url and --token-file)");
  CLI::Option* trajectory_policy = AddLocalFlags(*trajectory, trajectory_flags, true);
  trajectory_policy->required(false);

  std::string spec_path;
  int threads = 0;
  bool quiet = false;
  CLI::App* optimize = app.add_subcommand("optimize", "run a job locally in the foreground");
  optimize->add_option("--spec", spec_path, "job spec JSON file")->required();
  optimize->add_option("--threads", threads, "evaluation threads (0: all cores)")->check(CLI::Range(0, 4096));
  optimize->add_flag("--quiet", quiet, "no progress bar");

  std::string spec_block;
  bool spec_markdown = false;
  CLI::App* spec = app.add_subcommand(
      "spec", "print the field reference of job spec files: every field's type, unit, range, default");
  spec->add_option(
      "block", spec_block,
      "one block: job, condition, obstacles, episode, robot, algorithm, budget, evaluate, policy "
      "(default: all)");
  spec->add_flag("--markdown", spec_markdown, "markdown tables (as in docs/jobs.md)")->group("");

  bench::BenchOptions bench_options;
  CLI::App* bench = app.add_subcommand("bench", "measure the simulator's and the optimisers' speed (JSON)");
  bench->footer(bench::kBenchDescription);
  bench->add_flag("--quick", bench_options.quick, "short episodes and single runs: a smoke run, not figures");
  bench->add_option("--threads", bench_options.threads, "workers of the batch benchmark")
      ->check(CLI::Range(1, 4096));

  // Client verbs against a daemon.
  ClientFlags client_flags;
  std::string id;
  std::string status_filter;
  std::string job_filter;
  int64_t limit = 50;
  // A client verb below `parent` (the app, or a verb group such as `experiment`).
  auto add_client_on = [&](CLI::App& parent, const std::string& name, const std::string& help,
                           const std::string& id_help) {
    CLI::App* command = parent.add_subcommand(name, help);
    // Not CLI11's envname: it would fill the one shared variable from every subcommand's option.
    command->add_option("--url", client_flags.url, "daemon URL (else $TENSEGRITY_URL)")
        ->default_str(kDefaultUrl);
    command
        ->add_option(
            "--token-file", client_flags.token_file,
            "bearer token file (else $TENSEGRITY_TOKEN, $TENSEGRITY_TOKEN_FILE, data/tensegrity.token)")
        ->check(CLI::ExistingFile);
    command->add_flag("--json", client_flags.json, "print the daemon's JSON reply (for scripts)");
    if (!id_help.empty()) command->add_option("id", id, id_help)->required();
    return command;
  };
  auto add_client = [&](const std::string& name, const std::string& help, const std::string& id_help) {
    return add_client_on(app, name, help, id_help);
  };
  // trajectory of a stored policy: the daemon simulates it with the policy's own robot.
  std::string trajectory_policy_id;
  CLI::Option* trajectory_remote = trajectory->add_option("--policy-id,--id", trajectory_policy_id,
                                                          "a stored policy's id (simulated by the daemon)");
  trajectory_remote->excludes(trajectory_policy)->excludes("--robot");
  CLI::Option* trajectory_url = trajectory
                                    ->add_option("--url", client_flags.url,
                                                 "daemon URL, with --policy-id (else "
                                                 "$TENSEGRITY_URL)")
                                    ->default_str(kDefaultUrl);
  CLI::Option* trajectory_token =
      trajectory->add_option("--token-file", client_flags.token_file, "bearer token file, with --policy-id")
          ->check(CLI::ExistingFile);
  trajectory_url->needs(trajectory_remote);
  trajectory_token->needs(trajectory_remote);
  CLI::App* submit = add_client("submit", "submit a job spec", "");
  submit->add_option("--spec", spec_path, "job spec JSON file")->required();
  submit->footer("The fields of a job spec, with their ranges and defaults: tensegrity spec [BLOCK].");
  CLI::App* status = add_client("status", "show a job", "job id");
  CLI::App* wait = add_client("wait", "wait for a job to end, with a progress bar", "job id");
  wait->add_flag("--quiet", quiet, "no progress bar");
  CLI::App* jobs = add_client("jobs", "list jobs", "");
  jobs->add_option("--status", status_filter, "only jobs in these states (comma-separated)");
  jobs->add_option("--limit", limit, "page size")->check(CLI::Range(1, 1000));
  CLI::App* best = add_client("best", "print a job's best policy (JSON, ready for eval --policy)", "job id");
  CLI::App* policies = add_client("policies", "list policies", "");
  policies->add_option("--job", job_filter, "only the policy of this job");
  policies->add_option("--limit", limit, "page size")->check(CLI::Range(1, 1000));
  CLI::App* pause = add_client("pause", "pause a job", "job id");
  CLI::App* resume = add_client("resume", "resume a paused job", "job id");
  CLI::App* cancel = add_client("cancel", "cancel a job", "job id");
  int64_t extend_generations = 0;
  int64_t extend_evaluations = 0;
  CLI::App* extend = add_client(
      "extend", "add generations or evaluations to a job's budget (re-queues a completed job)", "job id");
  auto* extend_g = extend->add_option("--generations", extend_generations, "generations to add")
                       ->check(CLI::PositiveNumber);
  auto* extend_e = extend->add_option("--evaluations", extend_evaluations, "evaluations to add")
                       ->check(CLI::PositiveNumber);
  extend_g->excludes(extend_e)->default_str("");
  extend_e->default_str("");
  CLI::App* remove = add_client("delete", "delete a job that is not running", "job id");
  bool csv = false;
  CLI::App* history = add_client("history", "a job's per-generation statistics", "job id");
  history->add_flag("--csv", csv, "the daemon's CSV (every column, exact numbers)");
  int64_t events_after = 0;
  CLI::App* events =
      add_client("events", "a job's event log: its creation, state changes, extensions", "job id");
  events->add_option("--after", events_after, "only events after this event id")
      ->check(CLI::NonNegativeNumber);
  events->add_option("--limit", limit, "page size")->check(CLI::Range(1, 1000));
  CLI::App* population = add_client("population", "print a job's current population(s) (JSON)", "job id");
  std::string evaluate_condition;
  std::string evaluate_episode;
  std::vector<uint64_t> evaluate_seeds;
  int64_t evaluate_count = 0;
  uint64_t evaluate_first_seed = 0;
  std::vector<std::string> evaluate_sweeps;
  bool evaluate_wait = false;
  CLI::App* evaluate =
      add_client("evaluate", "evaluate a stored policy on the daemon (an evaluation job, optionally a sweep)",
                 "policy id");
  evaluate->add_option("--condition", evaluate_condition,
                       "condition JSON or shorthand (default: the policy's; with --sweep, the base)");
  evaluate->add_option("--episode", evaluate_episode, "episode JSON (default: the policy's)");
  auto* evaluate_seeds_option =
      evaluate->add_option("--seeds", evaluate_seeds, "evaluation seeds (default: 0)")->delimiter(',');
  auto* evaluate_count_option =
      evaluate->add_option("--count", evaluate_count, "N seeds: --seed, --seed + 1, ...")
          ->check(CLI::PositiveNumber)
          ->default_str("");
  evaluate->add_option("--seed", evaluate_first_seed, "with --count: the first seed")
      ->needs(evaluate_count_option);
  evaluate_seeds_option->excludes(evaluate_count_option);
  evaluate->add_option("--sweep", evaluate_sweeps,
                       "a sweep field and its levels, repeatable: FIELD=V1,V2,... for FIELD one of " +
                           base::Join(jobs::SweepFieldNames()) +
                           " (e.g. noise=0,0.1,0.5, obstacles=0.6,1.2 as densities, "
                           "broken_cable=each or =3,7)");
  evaluate->add_flag("--wait", evaluate_wait, "wait for the job, then print its levels");
  int test_seeds = 0;
  double test_start_jitter_m = 0.0;
  CLI::App* test = add_client(
      "test", "a stored policy's held-out test: the stored one, else computed on the daemon", "policy id");
  test->add_option("--seeds", test_seeds, "test seeds (default: its job's test block, else 10)")
      ->check(CLI::Range(1, 100));
  test->add_option("--start-jitter-m", test_start_jitter_m,
                   "the test condition's start jitter [m] (default: its job's, else 0.05)")
      ->check(CLI::Range(0.0, 5.0));
  // Experiments.
  CLI::App* experiment =
      app.add_subcommand("experiment", "an experiment: arms x runs of jobs, with statistics");
  experiment->require_subcommand(1);
  CLI::App* experiment_create = add_client_on(*experiment, "create", "submit an experiment request", "");
  experiment_create->add_option("--spec", spec_path, "experiment request JSON file (docs/experiments.md)")
      ->required();
  CLI::App* experiment_status =
      add_client_on(*experiment, "status", "an experiment's arms and comparisons tables", "experiment id");
  CLI::App* experiment_wait =
      add_client_on(*experiment, "wait", "wait for every job of an experiment to end, with a progress bar",
                    "experiment id");
  experiment_wait->add_flag("--quiet", quiet, "no progress bar");
  std::string export_table(jobs::kExperimentCsvTables[0]);
  std::string export_output;
  CLI::App* experiment_export = add_client_on(
      *experiment, "export", "an experiment's tidy CSV (curves, runs, comparisons or test_comparisons)",
      "experiment id");
  experiment_export
      ->add_option(
          "--table", export_table,
          "curves (one row per arm, run, generation), runs or comparisons (one row per pair of arms)")
      ->check(CLI::IsMember(
          std::vector<std::string>(jobs::kExperimentCsvTables.begin(), jobs::kExperimentCsvTables.end())));
  experiment_export->add_option("-o,--output", export_output, "write to this file (default: stdout)");
  CLI::App* experiments = add_client("experiments", "list experiments", "");
  experiments->add_option("--limit", limit, "page size")->check(CLI::Range(1, 1000));
  std::string backup_file;
  CLI::App* backup =
      add_client("backup", "write a consistent copy of the daemon's database to a new .db file", "");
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
    if (*trajectory && !*trajectory_remote) {
      if (!*trajectory_policy) throw UsageError{"trajectory: give --policy FILE or --policy-id ID"};
      return RunTrajectory(trajectory_flags);
    }
    if (*optimize) return RunOptimize(spec_path, threads, quiet);
    if (*spec) return RunSpec(spec_block, spec_markdown);
    if (*bench) return bench::RunBench(bench_options);

    if (client_flags.url.empty()) {
      const char* env = std::getenv("TENSEGRITY_URL");
      client_flags.url = env != nullptr && *env != '\0' ? env : kDefaultUrl;
    }
    server::ApiClient client(client_flags.url, Token(client_flags));
    auto show = [&](const server::ClientResponse& response, View view) {
      return PrintReply(response, client_flags, view);
    };
    const std::string job_path = "/v1/jobs/" + id;
    if (*trajectory) {
      std::vector<std::pair<std::string, std::string>> query;
      if (trajectory->count("--fps") > 0)
        query.emplace_back("fps", nlohmann::json(trajectory_flags.fps).dump());
      if (trajectory->count("--seed") > 0) query.emplace_back("seed", std::to_string(trajectory_flags.seed));
      if (!trajectory_flags.condition.empty()) query.emplace_back("condition", trajectory_flags.condition);
      if (!trajectory_flags.episode.empty()) query.emplace_back("episode", trajectory_flags.episode);
      if (trajectory_flags.csv) query.emplace_back("format", "csv");
      const server::ClientResponse response =
          client.Get("/v1/policies/" + trajectory_policy_id + "/trajectory", query);
      if (!Succeeded(response)) return PrintFailure(response, client_flags.url);
      std::cout << response.body << (response.body.ends_with('\n') ? "" : "\n");
      return 0;
    }
    if (*submit) {
      const nlohmann::json spec = ParseJsonText(ReadFile(spec_path), "--spec " + spec_path);
      return show(client.Post("/v1/jobs", spec.dump()), View::kJob);
    }
    if (*status) return show(client.Get(job_path), View::kJob);
    if (*wait) return RunWait(client, client_flags, id, quiet);
    if (*jobs) {
      std::string path = "/v1/jobs?limit=" + std::to_string(limit);
      if (!status_filter.empty()) path += "&status=" + status_filter;
      return show(client.Get(path), View::kJobs);
    }
    if (*best) return show(client.Get(job_path + "/best"), View::kJson);
    if (*policies) {
      std::string path = "/v1/policies?limit=" + std::to_string(limit);
      if (!job_filter.empty()) path += "&job_id=" + job_filter;
      return show(client.Get(path), View::kPolicies);
    }
    if (*pause) return show(client.Post(job_path + "/pause", "{}"), View::kJob);
    if (*resume) return show(client.Post(job_path + "/resume", "{}"), View::kJob);
    if (*cancel) return show(client.Post(job_path + "/cancel", "{}"), View::kJob);
    if (*extend) {
      if (!*extend_g && !*extend_e) throw UsageError{"extend: give --generations N or --evaluations N"};
      const nlohmann::json body = *extend_g ? nlohmann::json{{"generations", extend_generations}}
                                            : nlohmann::json{{"evaluations", extend_evaluations}};
      return show(client.Post(job_path + "/extend", body.dump()), View::kJob);
    }
    if (*remove) return show(client.Delete(job_path), View::kDeleted);
    if (*history) return show(WholeHistory(client, job_path, csv), csv ? View::kRaw : View::kHistory);
    if (*events) {
      return show(client.Get(job_path + "/events",
                             {{"after", std::to_string(events_after)}, {"limit", std::to_string(limit)}}),
                  View::kEvents);
    }
    if (*population) return show(client.Get(job_path + "/population"), View::kJson);
    if (*evaluate) {
      nlohmann::json body = nlohmann::json::object();
      if (!evaluate_condition.empty()) body["condition"] = JsonOrString(evaluate_condition, "--condition");
      if (!evaluate_episode.empty()) body["episode"] = ParseJsonText(evaluate_episode, "--episode");
      if (!evaluate_seeds.empty()) body["seeds"] = evaluate_seeds;
      if (evaluate->count("--count") > 0) {
        body["count"] = evaluate_count;
        if (evaluate->count("--seed") > 0) body["seed"] = evaluate_first_seed;
      }
      if (!evaluate_sweeps.empty()) body["sweep"] = SweepBody(evaluate_sweeps);
      const server::ClientResponse created = client.Post("/v1/policies/" + id + "/evaluate", body.dump());
      if (!evaluate_wait || !Succeeded(created)) return show(created, View::kJob);
      const nlohmann::json job = ReplyJson(created.body);
      if (job.is_discarded() || !job.contains("id")) return show(created, View::kJob);
      return RunWait(client, client_flags, job.at("id").get<std::string>(), true);
    }
    if (*test) {
      nlohmann::json body = nlohmann::json::object();
      if (test->count("--seeds") > 0) body["seeds"] = test_seeds;
      if (test->count("--start-jitter-m") > 0) body["start_jitter_m"] = test_start_jitter_m;
      return show(client.Post("/v1/policies/" + id + "/test", body.dump()), View::kJson);
    }
    const std::string experiment_path = "/v1/experiments/" + id;
    if (*experiment_create) {
      const nlohmann::json request = ParseJsonText(ReadFile(spec_path), "--spec " + spec_path);
      return show(client.Post("/v1/experiments", request.dump()), View::kExperiment);
    }
    if (*experiment_status) return show(client.Get(experiment_path), View::kExperiment);
    if (*experiment_wait) return RunExperimentWait(client, client_flags, id, quiet);
    if (*experiment_export) {
      const server::ClientResponse response =
          client.Get(experiment_path + "?format=csv&table=" + export_table);
      if (!Succeeded(response)) return PrintFailure(response, client_flags.url);
      if (export_output.empty()) {
        std::cout << response.body;
        return 0;
      }
      std::ofstream out(export_output, std::ios::binary);
      out << response.body;
      if (!out.flush()) throw UsageError{"cannot write '" + export_output + "'"};
      return 0;
    }
    if (*experiments)
      return show(client.Get("/v1/experiments?limit=" + std::to_string(limit)), View::kExperiments);
    if (*backup) {
      // The daemon wants an absolute path; a relative one is taken from this shell's folder.
      const std::string path = std::filesystem::absolute(backup_file).lexically_normal().string();
      return show(client.Post("/v1/backup", nlohmann::json{{"path", path}}.dump(
                                                -1, ' ', false, nlohmann::json::error_handler_t::replace)),
                  View::kJson);
    }
  } catch (const UsageError& e) {
    std::cerr << "tensegrity: " << e.message << "\n";
    return kUsageError;
  }
  return kUsageError;
}
