// Store: best policies of jobs and imported policies.
#include <bit>
#include <cstdio>
#include <utility>

#include "store/db.h"
#include "store/store.h"
#include "store/store_internal.h"

namespace store {

using internal::Connection;
using internal::Statement;

namespace {

constexpr std::string_view kPolicyColumns =
    "id, job_id, generation, fitness_m, policy, condition, robot, episode, created_at, updated_at";

Result<PolicyRecord> PolicyFromRow(const Statement& row) {
  PolicyRecord policy;
  policy.id = row.Int(0);
  policy.job_id = row.OptionalInt(1);
  policy.generation = row.OptionalInt(2);
  policy.fitness_m = row.OptionalDouble(3);
  const std::string what = "policy " + FormatId(policy.id);
  for (auto [column, target] : {std::pair{4, &policy.policy}, std::pair{5, &policy.condition},
                                std::pair{6, &policy.robot}, std::pair{7, &policy.episode}}) {
    BASE_TRY(value, internal::ParseJsonColumn(row.Text(column), what));
    *target = std::move(value).value();
  }
  policy.created_at = row.Text(8);
  policy.updated_at = row.Text(9);
  return policy;
}

// The policy whose `column` ("id" or "job_id") is `key`, if there is one.
Result<std::optional<PolicyRecord>> FindPolicy(Connection& connection, std::string_view column, int64_t key) {
  BASE_TRY(query, connection.Prepare("SELECT " + std::string(kPolicyColumns) + " FROM policies WHERE " +
                                     std::string(column) + " = ?"));
  if (Status bound = query->BindAll(key); !bound) return bound.error();
  BASE_TRY(row, query->Step());
  if (!*row) return std::optional<PolicyRecord>();
  BASE_TRY(policy, PolicyFromRow(*query));
  return std::optional<PolicyRecord>(std::move(policy).value());
}

// The policy FindPolicy found, or "not_found" for policy `policy_id`.
Result<PolicyRecord> Found(Result<std::optional<PolicyRecord>> found, int64_t policy_id) {
  if (!found) return found.error();
  if (!found->has_value()) return NotFound("id", "no policy " + FormatId(policy_id));
  return std::move(**found);
}

// Page tokens of the policy list. Newest-first pages: "<id>". Best-first pages: "<id>:<fitness>" where
// <fitness> is the 16 hex digits of the last fitness's bits, or "null" for a policy without fitness.
struct PolicyPosition {
  int64_t id = 0;
  std::optional<double> fitness_m;
};

std::string FitnessToken(const PolicyRecord& last) {
  std::string token = FormatId(last.id) + ":";
  if (!last.fitness_m) return token + "null";
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx",
                static_cast<unsigned long long>(std::bit_cast<uint64_t>(*last.fitness_m)));
  return token + hex;
}

Result<PolicyPosition> ParsePolicyToken(std::string_view token, PolicySort sort) {
  const Error invalid = InvalidId("page_token", "not a page token of this list");
  const size_t colon = token.find(':');
  if (sort == PolicySort::kCreatedDesc) {
    if (colon != std::string_view::npos) return invalid;
    Result<int64_t> id = ParseId(token);
    if (!id) return invalid;
    return PolicyPosition{*id, std::nullopt};
  }
  if (colon == std::string_view::npos) return invalid;
  Result<int64_t> id = ParseId(token.substr(0, colon));
  if (!id) return invalid;
  const std::string_view fitness = token.substr(colon + 1);
  if (fitness == "null") return PolicyPosition{*id, std::nullopt};
  if (fitness.size() != 16) return invalid;
  uint64_t bits = 0;
  for (char c : fitness) {
    int digit = 0;
    if (c >= '0' && c <= '9') {
      digit = c - '0';
    } else if (c >= 'a' && c <= 'f') {
      digit = c - 'a' + 10;
    } else {
      return invalid;
    }
    bits = bits << 4 | static_cast<uint64_t>(digit);
  }
  const double value = std::bit_cast<double>(bits);
  if (value != value) return invalid;  // NaN is never stored (it is NULL)
  return PolicyPosition{*id, value};
}

}  // namespace

namespace internal {

Result<PolicyText> SerialisePolicy(const NewPolicy& policy, const std::string& field) {
  if (!policy.policy.is_object()) return InvalidField(field + ".policy", "a policy body is a JSON object");
  PolicyText text;
  for (auto [value, target, name] : {std::tuple{&policy.policy, &text.policy, ".policy"},
                                     std::tuple{&policy.condition, &text.condition, ".condition"},
                                     std::tuple{&policy.robot, &text.robot, ".robot"},
                                     std::tuple{&policy.episode, &text.episode, ".episode"}}) {
    BASE_TRY(dumped, DumpJson(*value, field + name));
    *target = std::move(dumped).value();
  }
  return text;
}

Status UpsertBestPolicy(Connection& connection, int64_t id, const NewPolicy& policy, const PolicyText& text,
                        int64_t generation) {
  const std::string now(kNowSql);
  const int64_t policy_generation = policy.generation.value_or(generation);

  // Update the job's row in place (its id stays the one clients have seen) ...
  Status updated = connection.Run(
      "UPDATE policies SET generation = ?, fitness_m = ?, policy = ?, condition = ?, "
      "robot = ?, episode = ?, updated_at = " +
          now + " WHERE job_id = ?",
      policy_generation, policy.fitness_m, text.policy, text.condition, text.robot, text.episode, id);
  if (!updated) return updated;
  if (connection.Changes() > 0) return Done{};

  // ... or insert the first one.
  return connection.Run(
      "INSERT INTO policies (job_id, generation, fitness_m, policy, condition, robot, episode, created_at, "
      "updated_at) VALUES (?, ?, ?, ?, ?, ?, ?, " +
          now + ", " + now + ")",
      id, policy_generation, policy.fitness_m, text.policy, text.condition, text.robot, text.episode);
}

Result<int64_t> StorePolicyTest(Connection& connection, std::string_view column, int64_t key,
                                const PolicyTestUpdate& update, bool replace) {
  // Read the policy's body in the caller's transaction ...
  BASE_TRY(found, FindPolicy(connection, column, key));
  if (!found->has_value()) return Conflict("policy", "there is no policy to store the test with");
  const int64_t policy_id = (*found)->id;
  nlohmann::json* body = &(*found)->policy;

  // ... check that it is the one tested ...
  nlohmann::json untested = *body;
  untested.erase("test");
  if (untested != update.tested) {
    return Conflict("policy", "policy " + FormatId(policy_id) + " changed while it was tested");
  }
  if (!replace && body->contains("test")) {
    return Conflict("test", "policy " + FormatId(policy_id) + " has a stored test already");
  }

  // ... and write it with its test.
  (*body)["test"] = update.test;
  BASE_TRY(text, DumpJson(*body, "policy"));
  BASE_TRY(updated, connection.Run("UPDATE policies SET policy = ?, updated_at = " + std::string(kNowSql) +
                                       " WHERE id = ?",
                                   *text, policy_id));
  return policy_id;
}

}  // namespace internal

Result<PolicyRecord> Store::SetPolicyTest(int64_t policy_id, const PolicyTestUpdate& update) {
  return Write<PolicyRecord>("SetPolicyTest", [&](Connection& connection) -> Result<PolicyRecord> {
    if (Result<PolicyRecord> policy = Found(FindPolicy(connection, "id", policy_id), policy_id); !policy) {
      return policy.error();
    }
    BASE_TRY(stored, internal::StorePolicyTest(connection, "id", policy_id, update, /*replace=*/false));
    return Found(FindPolicy(connection, "id", policy_id), policy_id);
  });
}

Result<std::optional<PolicyRecord>> Store::BestPolicy(int64_t id) const {
  using Best = std::optional<PolicyRecord>;
  return Read<Best>([&](Connection& connection) -> Result<Best> {
    if (Status exists = internal::RequireJob(connection, id); !exists) return exists.error();
    return FindPolicy(connection, "job_id", id);
  });
}

Result<PolicyRecord> Store::GetPolicy(int64_t policy_id) const {
  return Read<PolicyRecord>([&](Connection& connection) -> Result<PolicyRecord> {
    return Found(FindPolicy(connection, "id", policy_id), policy_id);
  });
}

Result<Page<PolicyRecord>> Store::ListPolicies(const PolicyQuery& query) const {
  // Preamble: limit and token.
  if (Status limit = internal::CheckLimit(query.limit, "limit"); !limit) return limit.error();
  std::optional<PolicyPosition> after;
  if (!query.page_token.empty()) {
    BASE_TRY(position, ParsePolicyToken(query.page_token, query.sort));
    after = *position;
  }

  // Keyset pagination on the sort key: (fitness present, fitness, id) best first, or id newest first.
  std::string sql =
      "SELECT " + std::string(kPolicyColumns) + " FROM policies WHERE (?1 IS NULL OR job_id = ?1)";
  if (after && query.sort == PolicySort::kCreatedDesc) {
    sql += " AND id < ?2";
  } else if (after && after->fitness_m) {
    sql += " AND (fitness_m IS NULL OR fitness_m < ?3 OR (fitness_m = ?3 AND id < ?2))";
  } else if (after) {
    sql += " AND fitness_m IS NULL AND id < ?2";
  }
  sql += query.sort == PolicySort::kCreatedDesc ? " ORDER BY id DESC"
                                                : " ORDER BY fitness_m IS NULL, fitness_m DESC, id DESC";
  sql += " LIMIT ?4";

  return Read<Page<PolicyRecord>>([&](Connection& connection) -> Result<Page<PolicyRecord>> {
    BASE_TRY(statement, connection.Prepare(sql));
    // One row past the page tells whether another page follows.
    BASE_TRY(bound, statement->BindAll(query.job_id, after ? std::optional(after->id) : std::nullopt,
                                       after ? after->fitness_m : std::nullopt, query.limit + 1));
    Page<PolicyRecord> page;
    for (;;) {
      BASE_TRY(row, statement->Step());
      if (!*row) break;
      if (static_cast<int64_t>(page.items.size()) == query.limit) {
        page.next_page_token = query.sort == PolicySort::kCreatedDesc ? FormatId(page.items.back().id)
                                                                      : FitnessToken(page.items.back());
        break;
      }
      BASE_TRY(policy, PolicyFromRow(*statement));
      page.items.push_back(std::move(policy).value());
    }
    return page;
  });
}

Result<PolicyRecord> Store::ImportPolicy(const NewPolicy& policy) {
  BASE_TRY(text, internal::SerialisePolicy(policy, "policy"));
  return Write<PolicyRecord>("ImportPolicy", [&](Connection& connection) -> Result<PolicyRecord> {
    const std::string now(internal::kNowSql);
    BASE_TRY(inserted, connection.Run("INSERT INTO policies (job_id, generation, fitness_m, policy, "
                                      "condition, robot, episode, created_at, "
                                      "updated_at) VALUES (NULL, ?, ?, ?, ?, ?, ?, " +
                                          now + ", " + now + ")",
                                      policy.generation, policy.fitness_m, text->policy, text->condition,
                                      text->robot, text->episode));
    const int64_t policy_id = connection.LastInsertRowId();
    BASE_TRY(query,
             connection.Prepare("SELECT " + std::string(kPolicyColumns) + " FROM policies WHERE id = ?"));
    if (Status bound = query->BindAll(policy_id); !bound) return bound.error();
    BASE_TRY(row, query->Step());
    if (!*row) return Error{ErrorCode::kInternal, "", "imported policy vanished"};
    return PolicyFromRow(*query);
  });
}

}  // namespace store
