// Store: the generation commit (history, checkpoint, best policy, evaluations, progress in one
// transaction) and the reads of what it wrote.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <utility>

#include "base/json.h"
#include "store/db.h"
#include "store/store.h"
#include "store/store_internal.h"

namespace store {

using internal::Connection;
using internal::Statement;

namespace {

// Genomes are stored as the raw bytes of their doubles, which is little-endian IEEE-754 on every target
// we build for; the static_assert keeps a big-endian build from writing an incompatible file.
static_assert(std::endian::native == std::endian::little, "genome blobs are little-endian doubles");

std::vector<unsigned char> GenomeBytes(const std::vector<double>& genome) {
  std::vector<unsigned char> bytes(genome.size() * sizeof(double));
  if (!genome.empty()) std::memcpy(bytes.data(), genome.data(), bytes.size());
  return bytes;
}

Result<std::vector<double>> GenomeFromBytes(const std::vector<unsigned char>& bytes) {
  if (bytes.size() % sizeof(double) != 0) {
    return Error{ErrorCode::kCorrupt, "",
                 "a stored genome is " + std::to_string(bytes.size()) + " bytes, not whole doubles"};
  }
  std::vector<double> genome(bytes.size() / sizeof(double));
  if (!bytes.empty()) std::memcpy(genome.data(), bytes.data(), bytes.size());
  return genome;
}

// Two fitness values are the same when their bits are (NaN, stored as NULL, equals NaN).
bool SameValue(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

// The statistics that identify a generation's result; wall time is not part of it (it differs between
// a run and its recomputation).
bool SameStatistics(const GenerationStats& a, const GenerationStats& b) {
  return a.generation == b.generation && a.evaluations == b.evaluations &&
         a.reevaluations == b.reevaluations && SameValue(a.best_m, b.best_m) &&
         SameValue(a.best_so_far_m, b.best_so_far_m) && SameValue(a.mean_m, b.mean_m) &&
         SameValue(a.median_m, b.median_m) && SameValue(a.worst_m, b.worst_m);
}

constexpr std::string_view kGenerationColumns =
    "generation, evaluations, reevaluations, best_m, best_so_far_m, mean_m, median_m, worst_m, wall_s";

GenerationStats StatsFromRow(const Statement& row) {
  return GenerationStats{row.Int(0),    row.Int(1),    row.Int(2),    row.Double(3), row.Double(4),
                         row.Double(5), row.Double(6), row.Double(7), row.Double(8)};
}

// The id of job `id`'s best policy, if it has one.
Result<std::optional<int64_t>> BestPolicyId(Connection& connection, int64_t id) {
  BASE_TRY(query, connection.Prepare("SELECT id FROM policies WHERE job_id = ?"));
  if (Status bound = query->BindAll(id); !bound) return bound.error();
  BASE_TRY(row, query->Step());
  if (!*row) return std::optional<int64_t>();
  return std::optional<int64_t>(query->Int(0));
}

}  // namespace

Result<CommitOutcome> Store::CommitGeneration(int64_t id, const GenerationCommit& commit) {
  // Preamble: validate and serialise everything before the transaction starts.
  const GenerationStats& stats = commit.stats;
  const int64_t generation = stats.generation;
  if (generation < 1) return InvalidField("stats.generation", "generations are numbered from 1");
  if (stats.evaluations < 0) return InvalidField("stats.evaluations", "must be >= 0");
  if (stats.reevaluations < 0) return InvalidField("stats.reevaluations", "must be >= 0");
  if (commit.allowed_states.empty()) {
    return InvalidField("allowed_states", "a commit needs at least one state the job may be in");
  }
  std::vector<int64_t> indices;
  for (size_t i = 0; i < commit.evaluations.size(); ++i) {
    if (commit.evaluations[i].idx < 0) {
      return InvalidField("evaluations[" + std::to_string(i) + "].idx", "must be >= 0");
    }
    if (commit.evaluations[i].generation != generation) {
      return InvalidField("evaluations[" + std::to_string(i) + "].generation",
                          "must be the commit's generation " + std::to_string(generation));
    }
    indices.push_back(commit.evaluations[i].idx);
  }
  std::sort(indices.begin(), indices.end());
  if (std::adjacent_find(indices.begin(), indices.end()) != indices.end()) {
    return InvalidField("evaluations", "two evaluations have the same idx");
  }
  std::vector<unsigned char> checkpoint_bytes;
  if (commit.checkpoint) {
    try {
      nlohmann::json::to_msgpack(commit.checkpoint->state, checkpoint_bytes);
    } catch (const nlohmann::json::exception& e) {
      return InvalidField("checkpoint.state", std::string("cannot be encoded: ") + e.what());
    }
  }
  std::optional<internal::PolicyText> policy_text;
  if (commit.best_policy) {
    BASE_TRY(text, internal::SerialisePolicy(*commit.best_policy, "best_policy"));
    policy_text = std::move(text).value();
  }

  return Write<CommitOutcome>("CommitGeneration", [&](Connection& connection) -> Result<CommitOutcome> {
    // The job must be in an allowed state (a cancelled or paused job takes no more generations).
    BASE_TRY(job, internal::LoadJob(connection, id));
    if (!internal::Contains(commit.allowed_states, job->state)) {
      return Conflict("state", "job " + FormatId(id) + " is " + std::string(ToString(job->state)) + ", not " +
                                   internal::JoinStates(commit.allowed_states));
    }

    // A generation already committed: a no-op when it matches, else a conflict. A gap is a conflict.
    const int64_t last = job->progress.generation;
    if (generation <= last) {
      BASE_TRY(query, connection.Prepare("SELECT " + std::string(kGenerationColumns) +
                                         " FROM generations WHERE job_id = ? AND generation = ?"));
      if (Status bound = query->BindAll(id, generation); !bound) return bound.error();
      BASE_TRY(row, query->Step());
      if (!*row || !SameStatistics(StatsFromRow(*query), stats)) {
        return Conflict("stats.generation", "generation " + std::to_string(generation) + " of job " +
                                                FormatId(id) +
                                                " was already committed with other statistics");
      }
      BASE_TRY(policy_id, BestPolicyId(connection, id));
      return CommitOutcome{true, *policy_id};
    }
    if (generation != last + 1) {
      return Conflict("stats.generation",
                      "generation " + std::to_string(generation) + " of job " + FormatId(id) +
                          " does not follow its last committed generation " + std::to_string(last));
    }

    // The statistics row.
    BASE_TRY(history,
             connection.Run("INSERT INTO generations (job_id, " + std::string(kGenerationColumns) +
                                ") VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            id, generation, stats.evaluations, stats.reevaluations, stats.best_m,
                            stats.best_so_far_m, stats.mean_m, stats.median_m, stats.worst_m, stats.wall_s));

    // Retention, then the checkpoint: the newest checkpoint_retention stay beside the new one. Pruning
    // first lets the new checkpoint reuse the freed pages in this same transaction, so that a job's
    // checkpoints take the pages of checkpoint_retention + 1 states, not one more.
    if (commit.checkpoint) {
      BASE_TRY(pruned,
               connection.Run(
                   "DELETE FROM checkpoints WHERE job_id = ?1 AND generation NOT IN "
                   "(SELECT generation FROM checkpoints WHERE job_id = ?1 ORDER BY generation DESC LIMIT ?2)",
                   id, int64_t{options_.checkpoint_retention}));
      BASE_TRY(saved,
               connection.Run(
                   "INSERT INTO checkpoints (job_id, generation, schema_version, format, state, created_at) "
                   "VALUES (?, ?, ?, 'msgpack', ?, " +
                       std::string(internal::kNowSql) + ")",
                   id, generation, commit.checkpoint->schema_version, internal::Blob{checkpoint_bytes}));
    }

    // The best policy, when it improved.
    if (commit.best_policy) {
      BASE_TRY(upserted,
               internal::UpsertBestPolicy(connection, id, *commit.best_policy, *policy_text, generation));
    }

    // This generation's evaluations.
    if (!commit.evaluations.empty()) {
      BASE_TRY(insert, connection.Prepare("INSERT INTO evaluations (job_id, generation, idx, genome, score, "
                                          "seed) VALUES (?, ?, ?, ?, ?, ?)"));
      for (const EvaluationRecord& evaluation : commit.evaluations) {
        const std::vector<unsigned char> genome = GenomeBytes(evaluation.genome);
        // Seeds are unsigned 64-bit; the column holds their two's-complement bit pattern.
        BASE_TRY(bound, insert->BindAll(id, generation, evaluation.idx, internal::Blob{genome},
                                        evaluation.score, static_cast<int64_t>(evaluation.seed)));
        if (Status run = insert->Run(); !run) return run.error();
        insert->Reset();
      }
    }

    // The job's progress and heartbeat.
    const double best_fitness_m = commit.best_fitness_m.value_or(stats.best_so_far_m);
    const std::string now(internal::kNowSql);
    BASE_TRY(progress,
             connection.Run(
                 "UPDATE jobs SET generation = ?, evaluations = ?, reevaluations = ?, best_fitness_m = ?, "
                 "eta_s = ?, heartbeat_at = " +
                     now + ", updated_at = " + now + " WHERE id = ?",
                 generation, stats.evaluations, stats.reevaluations, best_fitness_m, commit.eta_s, id));

    BASE_TRY(policy_id, BestPolicyId(connection, id));
    return CommitOutcome{false, *policy_id};
  });
}

Result<std::vector<GenerationStats>> Store::ListGenerations(int64_t id, int64_t after, int64_t limit) const {
  if (limit < 1) return InvalidField("limit", "must be >= 1");
  return Read<std::vector<GenerationStats>>(
      [&](Connection& connection) -> Result<std::vector<GenerationStats>> {
        if (Status exists = internal::RequireJob(connection, id); !exists) return exists.error();
        BASE_TRY(query,
                 connection.Prepare(
                     "SELECT " + std::string(kGenerationColumns) +
                     " FROM generations WHERE job_id = ? AND generation > ? ORDER BY generation LIMIT ?"));
        if (Status bound = query->BindAll(id, after, limit); !bound) return bound.error();
        std::vector<GenerationStats> rows;
        for (;;) {
          BASE_TRY(row, query->Step());
          if (!*row) break;
          rows.push_back(StatsFromRow(*query));
        }
        return rows;
      });
}

Result<std::optional<CheckpointRecord>> Store::LatestCheckpoint(int64_t id) const {
  using Latest = std::optional<CheckpointRecord>;
  return Read<Latest>([&](Connection& connection) -> Result<Latest> {
    if (Status exists = internal::RequireJob(connection, id); !exists) return exists.error();
    BASE_TRY(
        query,
        connection.Prepare(
            "SELECT generation, schema_version, format, state, created_at FROM checkpoints WHERE job_id = ? "
            "ORDER BY generation DESC LIMIT 1"));
    if (Status bound = query->BindAll(id); !bound) return bound.error();
    BASE_TRY(row, query->Step());
    if (!*row) return Latest();

    // Decode the state (the format column leaves room for others later).
    CheckpointRecord checkpoint;
    checkpoint.job_id = id;
    checkpoint.generation = query->Int(0);
    checkpoint.schema_version = query->Int(1);
    if (query->Text(2) != "msgpack") {
      return Error{ErrorCode::kCorrupt, "",
                   "checkpoint of job " + FormatId(id) + " has unknown format " + query->Text(2)};
    }
    // Through the bounded decoder: a damaged or crafted blob can neither nest past base::kMaxJsonDepth
    // nor make the decoder recurse without bound.
    const std::vector<unsigned char> bytes = query->BlobBytes(3);
    auto state =
        base::ParseMessagePack(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
    if (!state) {
      return Error{ErrorCode::kCorrupt, "",
                   "checkpoint " + std::to_string(checkpoint.generation) + " of job " + FormatId(id) +
                       " cannot be decoded"};
    }
    checkpoint.state = std::move(state).value();
    checkpoint.created_at = query->Text(4);
    return Latest(std::move(checkpoint));
  });
}

Result<std::vector<int64_t>> Store::ListCheckpointGenerations(int64_t id) const {
  return Read<std::vector<int64_t>>([&](Connection& connection) -> Result<std::vector<int64_t>> {
    if (Status exists = internal::RequireJob(connection, id); !exists) return exists.error();
    BASE_TRY(query,
             connection.Prepare("SELECT generation FROM checkpoints WHERE job_id = ? ORDER BY generation"));
    if (Status bound = query->BindAll(id); !bound) return bound.error();
    std::vector<int64_t> generations;
    for (;;) {
      BASE_TRY(row, query->Step());
      if (!*row) break;
      generations.push_back(query->Int(0));
    }
    return generations;
  });
}

Result<std::vector<EvaluationRecord>> Store::ListEvaluations(int64_t id, int64_t after_generation,
                                                             int64_t through_generation) const {
  return Read<std::vector<EvaluationRecord>>(
      [&](Connection& connection) -> Result<std::vector<EvaluationRecord>> {
        if (Status exists = internal::RequireJob(connection, id); !exists) return exists.error();
        BASE_TRY(query, connection.Prepare("SELECT generation, idx, genome, score, seed FROM evaluations "
                                           "WHERE job_id = ? AND generation > ? "
                                           "AND generation <= ? ORDER BY generation, idx"));
        if (Status bound = query->BindAll(id, after_generation, through_generation); !bound)
          return bound.error();
        std::vector<EvaluationRecord> evaluations;
        for (;;) {
          BASE_TRY(row, query->Step());
          if (!*row) break;
          BASE_TRY(genome, GenomeFromBytes(query->BlobBytes(2)));
          evaluations.push_back(EvaluationRecord{query->Int(0), query->Int(1), std::move(genome).value(),
                                                 query->Double(3), static_cast<uint64_t>(query->Int(4))});
        }
        return evaluations;
      });
}

}  // namespace store
