#include "server/openapi.h"

#include <algorithm>
#include <regex>
#include <set>
#include <sstream>

#include "base/history.h"
#include "base/task.h"
#include "jobs/estimate.h"
#include "jobs/evaluation_job.h"
#include "jobs/experiment.h"
#include "jobs/spec.h"
#include "jobs/test_fitness.h"
#include "optim/registry.h"
#include "server/problem.h"
#include "server/seeds.h"
#include "sim/condition.h"
#include "sim/policy.h"
#include "store/records.h"

namespace server {
namespace {

using nlohmann::json;

json Ref(const std::string& component) { return {{"$ref", "#/components/schemas/" + component}}; }
// A reference or null.
json NullableRef(const std::string& component, const char* description) {
  return {{"anyOf", {Ref(component), {{"type", "null"}}}}, {"description", description}};
}

json Number(const char* description) { return {{"type", "number"}, {"description", description}}; }
// A property kept under its old name for one release (docs/http.md, "One name per quantity").
json Deprecated(json schema) {
  schema["deprecated"] = true;
  return schema;
}
json NullableNumber(const char* description) {
  return {{"type", {"number", "null"}}, {"description", description}};
}
json NullableInteger(const char* description) {
  return {{"type", {"integer", "null"}}, {"description", description}};
}
json NullableString(const char* description) {
  return {{"type", {"string", "null"}}, {"description", description}};
}
json Integer(const char* description, int64_t minimum = 0) {
  return {{"type", "integer"}, {"minimum", minimum}, {"description", description}};
}
json String(const char* description) { return {{"type", "string"}, {"description", description}}; }
json Timestamp(const char* description) {
  return {{"type", "string"}, {"format", "date-time"}, {"description", description}};
}
json Id(const char* description) {
  return {{"type", "string"}, {"pattern", "^[1-9][0-9]*$"}, {"description", description}};
}
json Array(json items, const char* description) {
  return {{"type", "array"}, {"items", std::move(items)}, {"description", description}};
}
// An object whose every listed property is present (the daemon always writes every key).
json Object(const char* description, json properties) {
  json required = json::array();
  for (const auto& [key, _] : properties.items()) required.push_back(key);
  return {{"type", "object"},
          {"description", description},
          {"properties", std::move(properties)},
          {"required", std::move(required)}};
}

// The components of an evaluation job's results per level (jobs/evaluation_job.h).
json EvaluationSchemas() {
  const auto figure = NullableNumber;
  json s = json::object();
  json summary = {{"n", Integer("values")}};
  for (const optim::SummaryFigure& f : optim::kSummaryFigures) summary[f.name] = figure(f.description);
  s["SampleSummary"] = Object(
      "The summary of a sample (optim::Summarize); a figure that is not defined (the sd of one value, "
      "anything of none) is null.",
      std::move(summary));
  json level = {{"level", Integer("its index; result rows carry it")},
                {"field",
                 {{"type", {"string", "null"}},
                  {"enum",
                   [] {
                     json names = jobs::SweepFieldNames();
                     names.push_back(nullptr);
                     return names;
                   }()},
                  {"description", "the swept field"}}},
                {"value", {{"description", "its value at this level (a number, or a cable index)"}}},
                {"condition", Ref("Condition")},
                {"seeds", Integer("episodes planned (the seeds)")},
                {"runs", Integer("episodes done")},
                {"distance_m", Ref("SampleSummary")},
                {"fitness_m", Ref("SampleSummary")},
                {"stable_fraction", figure("fraction of stable episodes")}};
  for (const jobs::LevelFigure& f : jobs::kLevelFigures) {
    level[std::string(f.key) + "_" + f.statistic] = figure(f.description);
  }
  s["EvaluationLevel"] = Object(
      "One level of an evaluation job (a plain evaluation has one, with field and value null): its "
      "condition and the summary of its episodes over seeds (figures null while it has none).",
      std::move(level));
  return s;
}

// The experiment replies (server/service_experiments.cc, jobs/experiment.cc; docs/experiments.md).
void AddExperimentSchemas(json& s) {
  const json set = {{"type", "object"}, {"description", "the dotted spec fields the arm sets over the base"}};
  // The summary's records as jobs/experiment.cc declares and writes them; the summary refers to its arms
  // and comparisons by component.
  s["ExperimentArmSummary"] = jobs::ExperimentArmSummaryFields().RecordSchema();
  s["ExperimentComparison"] = jobs::ExperimentComparisonFields().RecordSchema();
  json summary = jobs::ExperimentSummaryFields().RecordSchema();
  for (json* level : {&summary, &summary["properties"]["test"]}) {
    (*level)["properties"]["arms"]["items"] = Ref("ExperimentArmSummary");
    (*level)["properties"]["comparisons"]["items"] = Ref("ExperimentComparison");
  }
  s["ExperimentSummary"] = std::move(summary);
  // One job of an experiment as jobs::ExperimentRunFields() declares and writes it.
  s["ExperimentJob"] = jobs::ExperimentRunFields().RecordSchema();
  // Its labels as the request declares them (jobs::LabelsFields).
  const json labels = jobs::LabelsFields().Schema().at("properties");
  s["Experiment"] = Object(
      "An experiment: its request, its jobs with their states, and its summary.",
      {{"id", Id("the experiment id")},
       {"name", String("its name")},
       {"tags", labels.at("tags")},
       {"user_attrs", labels.at("user_attrs")},
       {"base", {{"type", "object"}, {"description", "the base job spec as given"}}},
       {"vary",
        {{"type", {"object", "null"}}, {"description", "the varied fields as given (null with arms)"}}},
       {"arms", Array(Object("An arm.", {{"name", String("its name")}, {"set", set}}), "the arms, by index")},
       {"runs", Integer("runs per arm", 1)},
       {"state",
        {{"type", "string"},
         {"enum", {"queued", "running", "paused", "completed", "failed", "cancelled"}},
         {"description", "from its jobs': running while one runs, queued while one waits, ..."}}},
       {"progress",
        Object("Over all its jobs.", {{"jobs", Integer("jobs")},
                                      {"completed", Integer("completed jobs")},
                                      {"by_state",
                                       {{"type", "object"},
                                        {"additionalProperties", {{"type", "integer"}}},
                                        {"description", "jobs per state"}}},
                                      {"fraction",
                                       {{"type", "number"},
                                        {"minimum", 0},
                                        {"maximum", 1},
                                        {"description", "mean share of the jobs' budgets done"}}},
                                      {"evaluations", Integer("episodes evaluated by all its jobs")}})},
       {"jobs", Array(Ref("ExperimentJob"), "by arm, then run")},
       {"summary", Ref("ExperimentSummary")},
       {"created_at", Timestamp("when it was submitted (UTC)")},
       {"updated_at", Timestamp("its last change (UTC)")}});
  s["ExperimentListItem"] =
      Object("An experiment in a list.", {{"id", Id("the experiment id")},
                                          {"name", String("its name")},
                                          {"tags", labels.at("tags")},
                                          {"user_attrs", labels.at("user_attrs")},
                                          {"arms", Array(String("an arm's name"), "its arms' names")},
                                          {"runs", Integer("runs per arm", 1)},
                                          {"jobs", Integer("its jobs")},
                                          {"created_at", Timestamp("when it was submitted (UTC)")},
                                          {"updated_at", Timestamp("its last change (UTC)")}});
  s["ExperimentList"] =
      Object("One page of experiments, newest first.",
             {{"experiments", Array(Ref("ExperimentListItem"), "the experiments of this page")},
              {"next_page_token", NullableString("pass as page_token for the next page; null on the last")}});
}

// The response bodies. Each is the shape that store/records.cc and server/service.cc write; the e2e test
// `openapi` validates live replies against them.
json ResponseSchemas() {
  json s = json::object();
  s["Problem"] = Object(
      "An error (RFC 9457 problem details). `type` resolves to a page describing the problem.",
      {{"type", {{"type", "string"}, {"description", "/problems/{slug}: the page describing this problem"}}},
       {"title", String("the reason phrase of the status")},
       {"status",
        {{"type", "integer"}, {"minimum", 400}, {"maximum", 599}, {"description", "the HTTP status"}}},
       {"detail", String("what went wrong, for people")},
       {"instance", String("the request path")},
       {"errors", Array(Object("One offending input value.",
                               {{"field", String("its dotted path, e.g. algorithm.samples")},
                                {"message", String("why it was refused")}}),
                        "one entry per bad field (422), at most 100 plus one that counts the rest")}});
  // A job's progress as store::ProgressFields() declares and writes it.
  s["Progress"] = store::ProgressFields().RecordSchema();
  // One episode as sim::EvaluationFields() declares and writes it, plus what the job adds.
  s["EvaluationResult"] = sim::EvaluationFields().RecordSchema();
  s["EvaluationResult"]["description"] = "One episode of an evaluation job (sim::Evaluation as JSON).";
  s["EvaluationResult"]["properties"]["level"] =
      Integer("the sweep level it belongs to (0 for a plain evaluation)");
  s["EvaluationResult"]["properties"]["condition"] = Ref("Condition");
  s["EvaluationResult"]["properties"]["episode"] = Ref("Episode");
  s["EvaluationResult"]["properties"]["fitness_m"] =
      Number("the episode's fitness under the evaluation's task (sim::TaskFitness_m) [m]");
  s.update(EvaluationSchemas());
  // The job resource: the members store::JobFields() declares and writes, with its nested records as
  // references to their components, then what the service adds to it (server/service.cc).
  s["Job"] = store::JobFields().RecordSchema();
  json& job = s["Job"]["properties"];
  job["spec"] = {{"anyOf", {Ref("JobSpec"), Ref("EvaluationJobSpec")}},
                 {"description", job["spec"]["description"]}};
  job["progress"] = Ref("Progress");
  job["best_test"] = {
      {"anyOf", {Ref("PolicyTest"), {{"type", "null"}}}},
      {"description", "an optimisation job's held-out test of its best policy (null until it has one)"}};
  job["results"] = {{"type", {"array", "null"}},
                    {"items", Ref("EvaluationResult")},
                    {"description", "an evaluation job's episodes, one per seed (null until it ran)"}};
  job["summary"] = {{"anyOf", {Ref("EvaluationSummary"), {{"type", "null"}}}},
                    {"description", "an evaluation job's summary over every episode (null until it ran)"}};
  job["levels"] = {
      {"type", {"array", "null"}},
      {"items", Ref("EvaluationLevel")},
      {"description",
       "an evaluation job's levels (one for a plain evaluation), each with its summary over seeds "
       "(null when its stored spec cannot be read)"}};
  s["EvaluationSummary"] =
      Object("An evaluation job's summary.",
             {{"runs", Integer("episodes")},
              {"distance_m", Ref("SampleSummary")},
              {"fitness_m", Ref("SampleSummary")},
              {"distance_mean_m", Deprecated(Number("deprecated: distance_m.mean [m]"))},
              {"distance_sd_m", Deprecated(Number("deprecated: distance_m.sd (0 for one run) [m]"))},
              {"fitness_mean_m", Deprecated(Number("deprecated: fitness_m.mean [m]"))},
              {"fitness_sd_m", Deprecated(Number("deprecated: fitness_m.sd (0 for one run) [m]"))}});
  s["EvaluationJobSpec"] = {
      {"type", "object"},
      {"description", "The stored spec of an evaluation job."},
      {"properties",
       {{"policy_id", Id("the evaluated policy")},
        {"policy", Ref("PolicyImport")},
        {"robot", {{"type", "object"}}},
        {"condition", Ref("Condition")},
        {"episode", Ref("Episode")},
        {"seeds", Array(Integer("a seed"), "the episodes' seeds")},
        {"task", Ref("Task")},
        {"levels",
         Array(Object("One level of a sweep.", {{"level", Integer("its index")},
                                                {"field", String("the swept field")},
                                                {"value", {{"description", "its value at this level"}}},
                                                {"condition", Ref("Condition")}}),
               "a sweep's levels (absent for a plain evaluation)")}}},
      {"required", {"policy_id", "policy", "condition", "episode", "seeds"}}};
  // The dry run of a submission (POST /v1/jobs?dry_run=true): the estimate as jobs::JobEstimateFields()
  // declares and writes it.
  s["JobEstimate"] = jobs::JobEstimateFields().RecordSchema();
  s["JobEstimateReply"] =
      Object("What a submission of the spec would run and cost; nothing is created.",
             {{"dry_run", {{"type", "boolean"}, {"const", true}, {"description", "always true"}}},
              {"spec", Ref("JobSpec")},
              {"estimate", Ref("JobEstimate")}});
  s["JobList"] =
      Object("One page of jobs, newest first.",
             {{"jobs", Array(Ref("Job"), "the jobs of this page")},
              {"next_page_token", NullableString("pass as page_token for the next page; null on the last")}});
  // The history row as base::HistoryRowFields() declares and writes it (JSON and CSV).
  s["HistoryRow"] = base::HistoryRowFields().RecordSchema();
  s["History"] =
      Object("A job's learning curve.",
             {{"job_id", Id("the job")},
              {"history", Array(Ref("HistoryRow"), "one row per generation, in order")},
              {"next_after",
               NullableInteger("pass as ?after= for the next page; null when this page was not full")}});
  // One event as store::EventFields() declares and writes it.
  s["Event"] = store::EventFields().RecordSchema();
  s["EventList"] =
      Object("One page of a job's event log, oldest first.",
             {{"job_id", Id("the job")},
              {"events", Array(Ref("Event"), "the events of this page")},
              {"next_after",
               NullableString("pass as ?after= for the next page; null when this page was not full")}});
  s["Population"] = Object(
      "The current population(s) of a job: one for centralized evolution, one per agent for CCEA.",
      {{"job_id", Id("the job")},
       {"algorithm", String("the algorithm's name")},
       {"generation", Integer("the generation they belong to")},
       {"members_total", Integer("the members of every population")},
       {"next_after", NullableInteger("pass as ?after= for the next page; null on the last page")},
       {"populations",
        Array({{"type", "object"},
               {"properties",
                {{"name", String("the population's name (an agent, or \"population\")")},
                 {"members",
                  Array({{"type", "object"},
                         {"properties",
                          {{"genome", Array({{"type", "number"}, {"minimum", 0}, {"maximum", 1}},
                                            "the member's genes in [0, 1]")},
                           {"fitness_m", NullableNumber("its fitness [m], null when not finite")},
                           {"history_length",
                            Integer(
                                "the episodes its fitness is the mean of (CCEA: its history of teams; 0 when "
                                "not yet scored)")}}},
                         {"required", {"genome", "fitness_m", "history_length"}}},
                        "the members")}}},
               {"required", {"name", "members"}}},
              "the populations")}});
  // What each algorithm adds to its view, as its registry row declares it (optim/registry.h,
  // Algorithm::population_extras), present only for it. A key two algorithms add must mean one thing.
  for (const optim::Algorithm* algorithm : optim::Algorithms()) {
    for (const auto& [key, schema] : algorithm->population_extras().items()) {
      json& property = s["Population"]["properties"][key];
      BASE_DEMAND_MSG(property.is_null(), key + " is added to the population view by two algorithms");
      property = schema;
      property["description"] = algorithm->name() + ": " + schema.value("description", "");
    }
  }
  s["Cable"] = Object("One cable's sinusoid y(t) = C + A sin(omega t + phi) (DESIGN.md §5).",
                      {{"C_m", Number("centre rest length [m]")},
                       {"A_m", Number("amplitude [m]")},
                       {"omega_rad_s", Number("angular frequency [rad/s]")},
                       {"phi_rad", Number("phase [rad]")}});
  s["Policy"] = {
      {"type", "object"},
      {"description",
       "A stored policy: its controller family (docs/model.md, \"Controllers\"), a sinusoid's 24 cables or "
       "another family's parameters, its genome, where it came from and its fitness."},
      {"properties",
       {{"id", Id("the policy id")},
        {"job_id", NullableString("the job that found it; null when imported")},
        {"generation", {{"type", {"integer", "null"}}, {"description", "the generation that found it"}}},
        {"fitness_m", NullableNumber("its fitness [m] (re-evaluated mean where the job re-evaluates)")},
        {"evaluation_seed",
         {{"type", {"integer", "null"}},
          {"description", "the seed that reproduces fitness_m with `tensegrity eval --seed`"}}},
        {"kind", sim::PolicySignalsFields().Schema().at("properties").at("kind")},
        {"cables",
         {{"type", "array"},
          {"items", Ref("Cable")},
          {"minItems", 24},
          {"maxItems", 24},
          {"description", "a sinusoid's 24 cables"}}},
        {"oscillators",
         Array({{"type", "object"}}, "a cpg policy's 24 oscillators, derived from its genome")},
        {"gains",
         {{"type", "object"}, {"description", "a feedback policy's gains, derived from its genome"}}},
        {"genome",
         Array({{"type", "number"}}, "the family's genes in [0, 1] (sinusoid 96, cpg 168, feedback 9)")},
        {"reduced_genome", Array({{"type", "number"}}, "a hand-coded policy's genes")},
        {"robot", {{"type", {"object", "null"}}, {"description", "the robot it was found on"}}},
        {"condition", NullableRef("Condition", "the condition it was found under")},
        {"episode", NullableRef("Episode", "the episode it was found with")},
        {"task", Ref("Task")},
        {"test", Ref("PolicyTest")},
        {"created_at", Timestamp("when it was stored (UTC)")},
        {"updated_at", Timestamp("its last change (UTC)")}}},
      {"required", {"id", "created_at"}}};
  s["PolicyTest"] = jobs::PolicyTestSchema();
  s["PolicyTestReply"] =
      Object("The held-out test of a policy.",
             {{"policy_id", Id("the policy")},
              {"test", Ref("PolicyTest")},
              {"stored",
               {{"type", "boolean"}, {"description", "whether this is the test stored with the policy"}}}});
  s["PolicyList"] =
      Object("One page of policies.",
             {{"policies", Array(Ref("Policy"), "the policies of this page")},
              {"next_page_token", NullableString("pass as page_token for the next page; null on the last")}});
  s["Trajectory"] = {
      {"type", "object"},
      {"description", "The frames of one episode of a policy, for replay (DESIGN.md §12)."},
      {"properties",
       {{"fps", Number("frames per second of simulated time")},
        {"layout",
         Object("The robot's structure.",
                {{"rods", Array(Array({{"type", "integer"}}, "the two node indices"), "6 rods")},
                 {"cables", Array(Array({{"type", "integer"}}, "the two node indices"), "24 cables")},
                 {"payload_cables",
                  Array(Array({{"type", "integer"}}, "the rod end the cable holds"), "the payload's cables")},
                 {"rod_radius_m", Number("rod radius [m]")},
                 {"payload_radius_m", Number("payload radius [m]")}})},
        {"obstacles",
         Array(Object("A half sphere on the ground.",
                      {{"center_m", Array({{"type", "number"}},
                                          "its centre x, y, z (z = 0, or the terrain's height there) [m]")},
                       {"radius_m", Number("its radius [m]")}}),
               "the obstacles")},
        {"terrain", NullableRef("TrajectoryTerrain", "the terrain of the episode; null: flat ground")},
        {"frames",
         Array(
             Object(
                 "The state at one time.",
                 {{"t_s", Number("time since the drop (the settle phase comes first) [s]")},
                  {"nodes", Array(Array({{"type", "number"}}, "x, y, z [m]"), "the 12 rod ends")},
                  {"payload", Array({{"type", "number"}}, "the payload's centre x, y, z [m]")},
                  {"rest_lengths_m", Array({{"type", "number"}}, "the 24 cables' rest lengths [m]")},
                  {"tensions_N", Array({{"type", "number"}}, "the 24 cables' tensions [N]")},
                  {"sensors",
                   Object("The latest sensor reading (docs/model.md, \"Sensing\").",
                          {{"t_s", Number("when it was taken, in its phase's time (settle or control) [s]")},
                           {"contacts", Array({{"type", "integer"}}, "the rod ends touching")},
                           {"cable_length_m", Array({{"type", "number"}}, "the 24 sensed lengths [m]")},
                           {"cable_tension_N", Array({{"type", "number"}}, "the 24 sensed tensions [N]")},
                           {"orientation", Array({{"type", "number"}}, "body to world, row-major")},
                           {"rate_rad_s", Array({{"type", "number"}}, "angular rate, body frame [rad/s]")},
                           {"specific_force_m_s2",
                            Array({{"type", "number"}}, "accelerometer, body frame [m/s^2]")},
                           {"base_face", Integer("the face of 20 facing the ground")}})}}),
             "the frames in time order")}}},
      {"required", {"fps", "layout", "obstacles", "terrain", "frames"}}};
  s["TrajectoryTerrain"] = Object(
      "Rough terrain (condition.terrain, docs/model.md \"Terrain\"): the height at (x, y) is peak_m sum_j "
      "cos(k_j . (x, y) + phase_j); the physics samples it cell_m apart over [-extent_m, extent_m]^2, each "
      "grid square split along its diagonal from (i, j + 1) to (i + 1, j).",
      {{"peak_m", Number("each wave's peak height: the RMS height amplitude_m x sqrt(2 / 16) [m]")},
       {"waves", Array(Object("One plane wave.",
                              {{"k_rad_per_m", Array({{"type", "number"}}, "its wave vector kx, ky [rad/m]")},
                               {"phase_rad", Number("its phase [rad]")}}),
                       "the 16 waves")},
       {"cell_m", Number("the grid spacing of the physics height field [m]")},
       {"extent_m", Number("the half side of the square the height field covers [m]")},
       {"samples_per_side", Integer("grid samples per side of the square", 1)}});
  s["Health"] = {
      {"type", "object"},
      {"description",
       "Liveness: `degraded` (still 200: the daemon serves; the container's health check fails on it) when "
       "the store is failing, or an MPI evaluator rank is silent."},
      {"properties",
       {{"status", {{"type", "string"}, {"enum", {"ok", "degraded"}}}},
        {"version", String("the daemon's version (as tensegrity_build_info of /metrics)")},
        {"uptime_s", Number("time since the daemon started [s]")},
        {"active_jobs", Integer("jobs running now")},
        {"mpi_ranks", Integer("processes of the MPI job the daemon runs in (1 without MPI; docs/mpi.md)", 1)},
        {"store", String("the store's fault, when degraded")},
        {"mpi", String("the silent MPI ranks in words, when degraded by the MPI watchdog (docs/mpi.md)")},
        {"mpi_silent_ranks",
         Array(Object("An evaluator rank that has answered nothing for at least --mpi-watchdog-s.",
                      {{"rank", Integer("its MPI rank", 1)},
                       {"silent_s", Number("since its last message [s]")}}),
               "the silent MPI ranks, when degraded by the MPI watchdog")}}},
      {"required", {"status", "version", "uptime_s", "active_jobs", "mpi_ranks"}}};
  s["Deleted"] =
      Object("A deleted job.", {{"deleted", {{"type", "boolean"}, {"const", true}}}, {"id", Id("the job")}});
  s["BackupResult"] = Object("A backup written.",
                             {{"path", String("the new file")}, {"size_bytes", Integer("its size [bytes]")}});
  AddExperimentSchemas(s);
  return s;
}

const std::vector<ProblemType> kProblemTypes = {
    {"bad-request", 400,
     "The request is malformed: the body is not JSON (multipart bodies are refused too) or is empty where "
     "one is needed."},
    {"unauthorized", 401,
     "The daemon was started with --token-file and the request has no valid `Authorization: Bearer TOKEN` "
     "header."},
    {"forbidden", 403,
     "A browser page from a foreign origin tried to change state; start the daemon with --allow-origin "
     "ORIGIN to allow it."},
    {"not-found", 404,
     "No route, job, policy or experiment with that path or id (ids are positive integers)."},
    {"method-not-allowed", 405,
     "The path exists but not with this method; the `Allow` header lists the methods it has."},
    {"conflict", 409,
     "The job is in the wrong state for the request (for example pausing a completed job, deleting a running "
     "one)."},
    {"content-too-large", 413, "The body is larger than --body-limit-bytes (1 MiB by default)."},
    {"range-not-satisfiable", 416,
     "A malformed Range header (well-formed ones are ignored: replies are always whole)."},
    {"unprocessable-content", 422,
     "The body or a query parameter is well-formed but invalid, or a query parameter is not one the route "
     "takes: `errors` names every bad field (or parameter) with its "
     "dotted path and why."},
    {"internal-server-error", 500, "A bug in the daemon; the log has the cause."},
    {"not-implemented", 501, "The route is part of the API but not built yet."},
    {"service-unavailable", 503,
     "The database is unavailable, the limit of unfinished jobs (--max-unfinished-jobs) is reached, or the "
     "daemon is stopping; retry later."},
    {"insufficient-storage", 507,
     "The database is past --max-store-mib, so no more jobs are taken (running jobs go on; delete jobs to "
     "make room), or a backup's file system lacks the database's size plus --backup-reserve-mib (`errors` "
     "names `path`)."},
};

std::string HtmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

const char* kStyle =
    "<style>body{font-family:system-ui,sans-serif;max-width:70rem;margin:2rem auto;padding:0 "
    "1rem;line-height:1.4}"
    "code,pre{background:#f4f4f4;padding:0 .2rem}table{border-collapse:collapse;margin:.5rem 0}"
    "td,th{border:1px solid #ccc;padding:.2rem .5rem;text-align:left;vertical-align:top}"
    ".op{border-left:4px solid #36c;padding-left:.8rem;margin:1.5rem "
    "0}.m{font-weight:bold;text-transform:uppercase}</style>";

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

const std::vector<ProblemType>& ProblemTypes() { return kProblemTypes; }

// The document's component schemas, made once: the replies' (ResponseSchemas) and the requests' (their
// field declarations), with every seed's schema widened to "or its digits" (server/seeds.h).
const json& ComponentSchemas() {
  static const json* schemas = [] {
    auto* made = new json(ResponseSchemas());
    json& schemas = *made;
    schemas["JobSpec"] = jobs::JobSpecSchema();
    schemas["ExperimentRequest"] = jobs::ExperimentRequestSchema();
    // The algorithm block (of a job spec, and of an experiment's base spec) as references to one component
    // per registry row: a discriminator can select only named schemas.
    for (json* algorithm : {&schemas["JobSpec"]["properties"]["algorithm"],
                            &schemas["ExperimentRequest"]["properties"]["base"]["properties"]["algorithm"]}) {
      const json description = algorithm->value("description", json(""));
      *algorithm = optim::AlgorithmSchema("#/components/schemas/");
      (*algorithm)["description"] = description;
    }
    for (const optim::Algorithm* row : optim::Algorithms()) {
      schemas[optim::AlgorithmSchemaName(*row)] = row->Schema();
    }
    schemas["EvaluationRequest"] = jobs::EvaluationRequestSchema();
    schemas["ExtendRequest"] = jobs::ExtendRequestSchema();
    schemas["BackupRequest"] = jobs::BackupRequestSchema();
    schemas["PolicyImport"] = jobs::PolicyImportSchema();
    // The test block as a request: a test of no seeds is refused (the job spec's 0 disables its test).
    schemas["PolicyTestRequest"] = jobs::TestFields().Schema();
    schemas["PolicyTestRequest"]["properties"]["seeds"]["minimum"] = 1;
    schemas["Condition"] = sim::ConditionFields().Schema();
    schemas["Episode"] = sim::EpisodeFields().Schema();
    schemas["Task"] = base::TaskFields().Schema();
    // A reply's seeds are strings with ?seeds=string (server/seeds.h): every seed's schema says so.
    SeedSchemasAsStrings(schemas);
    return made;
  }();
  return *schemas;
}

bool SchemaHoldsSeeds(const std::string& name) {
  const json& schemas = ComponentSchemas();
  std::set<std::string> seen;
  std::vector<const json*> stack;
  const auto push_ref = [&](const std::string& ref) {
    const std::string component = ref.substr(ref.rfind('/') + 1);
    if (seen.insert(component).second && schemas.contains(component)) stack.push_back(&schemas[component]);
  };
  push_ref(name);
  while (!stack.empty()) {
    const json& node = *stack.back();
    stack.pop_back();
    if (node.is_object()) {
      if (node.contains("$ref") && node["$ref"].is_string()) push_ref(node["$ref"]);
      if (node.contains("properties") && node["properties"].is_object()) {
        for (const auto& [key, property] : node["properties"].items()) {
          if (IsSeedProperty(key, property)) return true;
        }
      }
    }
    if (node.is_structured()) {
      for (const json& child : node) stack.push_back(&child);
    }
  }
  return false;
}

json OpenApiDocument(const std::vector<Route>& routes, const OpenApiOptions& options) {
  const std::regex kParam(R"(\{([a-z_]+)\})");
  json paths = json::object();
  std::set<std::string> tags;
  for (const Route& route : routes) {
    json parameters = json::array();
    const std::string path = route.path;
    for (std::sregex_iterator it(path.begin(), path.end(), kParam), end; it != end; ++it) {
      const std::string name = (*it)[1].str();
      json schema =
          name == "id" ? json{{"type", "string"}, {"pattern", "^[1-9][0-9]*$"}} : json{{"type", "string"}};
      parameters.push_back(
          {{"name", name},
           {"in", "path"},
           {"required", true},
           {"description", name == "id" ? "the resource's id (a positive integer)" : "the " + name},
           {"schema", schema}});
    }
    for (const Param& param : route.query) {
      parameters.push_back({{"name", param.name},
                            {"in", "query"},
                            {"required", false},
                            {"description", param.description},
                            {"schema", param.schema}});
    }
    json responses = json::object();
    for (const Outcome& outcome : route.responses) {
      json response = {{"description", outcome.description}};
      if (outcome.media[0] != '\0') {
        const bool is_json = std::string(outcome.media) == kJsonContentType;
        json schema = outcome.schema[0] != '\0' ? Ref(outcome.schema)
                      : is_json                 ? json{{"type", "object"}}
                                                : json{{"type", "string"}};
        // A list of media types ("text/javascript, text/css") documents each with the same schema.
        response["content"] = json::object();
        const std::string media = outcome.media;
        for (size_t start = 0; start < media.size();) {
          const size_t end = std::min(media.find(", ", start), media.size());
          response["content"][media.substr(start, end - start)] = {{"schema", schema}};
          start = end + 2;
        }
        if (outcome.csv) {
          response["content"]["text/csv"] = {
              {"schema", {{"type", "string"}, {"description", "the same rows as CSV with a header row"}}}};
        }
      }
      if (outcome.location) {
        response["headers"] = {
            {"Location",
             {{"description", "the path of the created resource"}, {"schema", {{"type", "string"}}}}}};
      }
      responses[std::to_string(outcome.status)] = std::move(response);
    }
    std::vector<int> problems = route.problems;
    if (route.auth && options.token_required) problems.push_back(401);
    if (std::string(route.method) != "GET") problems.push_back(403);
    problems.push_back(422);  // any route: a query parameter it does not declare
    problems.push_back(500);
    for (int status : problems) {
      const std::string key = std::to_string(status);
      if (responses.contains(key)) continue;
      responses[key] = {{"description", StatusTitle(status)},
                        {"content", {{kProblemContentType, {{"schema", Ref("Problem")}}}}}};
    }
    json operation = {{"operationId", route.operation_id},
                      {"tags", {route.tag}},
                      {"summary", route.summary},
                      {"description", route.description},
                      {"responses", responses}};
    if (!parameters.empty()) operation["parameters"] = parameters;
    if (route.request[0] != '\0') {
      operation["requestBody"] = {{"required", route.body_required},
                                  {"content", {{kJsonContentType, {{"schema", Ref(route.request)}}}}}};
    }
    if (!route.auth) operation["security"] = json::array();
    tags.insert(route.tag);
    paths[route.path][Lower(route.method)] = operation;
  }

  const json& schemas = ComponentSchemas();

  json tag_list = json::array();
  const std::map<std::string, std::string> kTagText = {
      {"jobs", "Optimisation and evaluation jobs: submit, watch, pause, resume, cancel, extend."},
      {"policies", "Policies found by jobs or imported: query, export, evaluate, replay."},
      {"experiments",
       "Multi-seed experiments comparing methods: arms x runs of jobs, with statistics "
       "(docs/experiments.md)."},
      {"operations", "Health, metrics, backups."},
      {"documentation", "This document, its readable form and the problem types."},
      {"dashboard", "The web dashboard served at / (docs/dashboard.md) and its embedded files."}};
  for (const std::string& tag : tags) {
    auto it = kTagText.find(tag);
    tag_list.push_back({{"name", tag}, {"description", it == kTagText.end() ? tag : it->second}});
  }
  json document = {
      {"openapi", "3.1.0"},
      {"info",
       {{"title", "tensegrityd"},
        {"version", options.version},
        {"description",
         "Learns to make a six-rod tensegrity robot roll: optimisation jobs (centralized evolution, "
         "cooperative coevolution, hand-coded, CMA-ES and NLopt baselines) on a Bullet simulation, the "
         "policies they find, and their evaluation. Errors are application/problem+json (RFC 9457); each "
         "`type` resolves to a page under /problems/. A readable form of this document is at /docs."}}},
      {"servers", {{{"url", "/"}, {"description", "this daemon"}}}},
      {"tags", tag_list},
      {"paths", paths},
      {"components", {{"schemas", schemas}}}};
  // The bearer scheme is always declared, so that a client generated from a daemon without a token
  // authenticates to one with a token; without a token it is optional (the empty requirement: none).
  document["components"]["securitySchemes"] = {
      {"bearer",
       {{"type", "http"},
        {"scheme", "bearer"},
        {"description", options.token_required
                            ? "the token of --token-file (this daemon requires it)"
                            : "the token of --token-file (this daemon runs with --no-token: optional)"}}}};
  document["security"] = options.token_required ? json::array({{{"bearer", json::array()}}})
                                                : json::array({json::object(), {{"bearer", json::array()}}});
  return document;
}

std::string ProblemPageHtml(const std::string& slug) {
  for (const ProblemType& type : kProblemTypes) {
    if (type.slug != slug) continue;
    return "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>" +
           HtmlEscape(StatusTitle(type.status)) + " - tensegrityd</title>" + kStyle + "</head><body><h1>" +
           std::to_string(type.status) + " " + HtmlEscape(StatusTitle(type.status)) + "</h1><p>" +
           HtmlEscape(type.meaning) +
           "</p><p>The body is <code>application/problem+json</code>: <code>type</code> (this page), "
           "<code>title</code>, <code>status</code>, <code>detail</code>, <code>instance</code> (the "
           "request path) and <code>errors</code> (one <code>{field, message}</code> per bad field). "
           "See <a href=\"/docs\">the API reference</a>.</p></body></html>";
  }
  return "";
}

namespace {

// The type of a schema as one short text ("integer [1, 1000]", "Job", "array of Cable").
std::string TypeText(const json& schema) {
  if (schema.contains("$ref")) {
    const std::string ref = schema["$ref"];
    const std::string name = ref.substr(ref.rfind('/') + 1);
    return "<a href=\"#schema-" + name + "\">" + name + "</a>";
  }
  std::string text;
  if (schema.contains("type")) {
    text = schema["type"].is_array() ? [&] {
      std::string joined;
      for (const auto& t : schema["type"]) joined += (joined.empty() ? "" : " | ") + t.get<std::string>();
      return joined;
    }()
                                     : schema["type"].get<std::string>();
  } else if (schema.contains("anyOf") || schema.contains("oneOf")) {
    for (const auto& option : schema.contains("anyOf") ? schema["anyOf"] : schema["oneOf"]) {
      text += (text.empty() ? "" : " | ") + TypeText(option);
    }
  } else {
    text = "any";
  }
  if (schema.contains("items")) text += " of " + TypeText(schema["items"]);
  if (schema.contains("enum")) {
    std::string values;
    for (const auto& v : schema["enum"]) values += (values.empty() ? "" : ", ") + v.dump();
    text += " (one of " + HtmlEscape(values) + ")";
  }
  if (schema.contains("minimum") || schema.contains("maximum")) {
    text += " [" + (schema.contains("minimum") ? schema["minimum"].dump() : "") + ", " +
            (schema.contains("maximum") ? schema["maximum"].dump() : "") + "]";
  }
  return text;
}

std::string FieldTable(const json& schema) {
  if (!schema.contains("properties")) return "<p>" + TypeText(schema) + "</p>";
  std::set<std::string> required;
  if (schema.contains("required")) {
    for (const auto& r : schema["required"]) required.insert(r.get<std::string>());
  }
  std::string out = "<table><tr><th>field</th><th>type</th><th>default</th><th>description</th></tr>";
  for (const auto& [name, property] : schema["properties"].items()) {
    out +=
        "<tr><td><code>" + HtmlEscape(name) + "</code>" + (required.count(name) ? " *" : "") + "</td><td>" +
        TypeText(property) + "</td><td>" +
        (property.contains("default") ? "<code>" + HtmlEscape(property["default"].dump()) + "</code>" : "") +
        "</td><td>" + HtmlEscape(property.value("description", "")) + "</td></tr>";
  }
  return out + "</table>";
}

}  // namespace

std::string DocsHtml(const json& document) {
  // The token is required unless the document's requirements offer none (the empty alternative).
  const bool token_required =
      document.contains("security") &&
      std::ranges::none_of(document["security"], [](const json& requirement) { return requirement.empty(); });
  std::ostringstream out;
  out << "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>tensegrityd API "
         "reference</title>"
      << kStyle << "</head><body><h1>tensegrityd API reference</h1><p>"
      << HtmlEscape(document["info"].value("description", "")) << "</p><p>Version "
      << HtmlEscape(document["info"].value("version", "")) << ". The machine-readable document is "
      << "<a href=\"/v1/openapi.json\">/v1/openapi.json</a> (OpenAPI 3.1)."
      << (token_required ? " Every route marked 🔒 needs <code>Authorization: Bearer TOKEN</code>." : "")
      << "</p>";
  for (const auto& tag : document["tags"]) {
    const std::string name = tag["name"];
    out << "<h2 id=\"tag-" << HtmlEscape(name) << "\">" << HtmlEscape(name) << "</h2><p>"
        << HtmlEscape(tag.value("description", "")) << "</p>";
    for (const auto& [path, methods] : document["paths"].items()) {
      for (const auto& [method, operation] : methods.items()) {
        if (operation["tags"][0] != name) continue;
        const bool secured = token_required && !operation.contains("security");
        out << "<div class=\"op\" id=\"op-" << HtmlEscape(operation["operationId"])
            << "\"><h3><span class=\"m\">" << HtmlEscape(method) << "</span> <code>" << HtmlEscape(path)
            << "</code>" << (secured ? " 🔒" : "") << "</h3><p><b>"
            << HtmlEscape(operation.value("summary", "")) << ".</b> "
            << HtmlEscape(operation.value("description", "")) << " <small>(operationId <code>"
            << HtmlEscape(operation["operationId"]) << "</code>)</small></p>";
        if (operation.contains("parameters")) {
          out << "<table><tr><th>parameter</th><th>in</th><th>type</th><th>description</th></tr>";
          for (const auto& p : operation["parameters"]) {
            out << "<tr><td><code>" << HtmlEscape(p["name"]) << "</code></td><td>" << HtmlEscape(p["in"])
                << "</td><td>" << TypeText(p["schema"]) << "</td><td>"
                << HtmlEscape(p.value("description", "")) << "</td></tr>";
          }
          out << "</table>";
        }
        if (operation.contains("requestBody")) {
          const auto& content = operation["requestBody"]["content"];
          out << "<p>Body (" << (operation["requestBody"].value("required", false) ? "required" : "optional")
              << "): " << TypeText(content.begin().value()["schema"]) << "</p>";
        }
        out << "<table><tr><th>status</th><th>meaning</th><th>body</th></tr>";
        for (const auto& [status, response] : operation["responses"].items()) {
          std::string body;
          if (response.contains("content")) {
            for (const auto& [media, value] : response["content"].items()) {
              body += (body.empty() ? "" : "; ") + HtmlEscape(media) + " " + TypeText(value["schema"]);
            }
          }
          out << "<tr><td>" << status << "</td><td>" << HtmlEscape(response.value("description", ""))
              << "</td><td>" << body << "</td></tr>";
        }
        out << "</table></div>";
      }
    }
  }
  out << "<h2>Schemas</h2>";
  for (const auto& [name, schema] : document["components"]["schemas"].items()) {
    out << "<h3 id=\"schema-" << HtmlEscape(name) << "\">" << HtmlEscape(name) << "</h3><p>"
        << HtmlEscape(schema.value("description", "")) << "</p>" << FieldTable(schema);
  }
  out << "<h2>Problem types</h2><table><tr><th>type</th><th>status</th><th>meaning</th></tr>";
  for (const ProblemType& type : kProblemTypes) {
    out << "<tr><td><a href=\"/problems/" << type.slug << "\">/problems/" << type.slug << "</a></td><td>"
        << type.status << "</td><td>" << HtmlEscape(type.meaning) << "</td></tr>";
  }
  out << "</table></body></html>";
  return out.str();
}

}  // namespace server
