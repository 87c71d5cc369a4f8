// Declarative JSON blocks: each block of a spec (condition, episode, an algorithm's config, the job
// spec) declares its fields once, with name, type, unit, range, default and a one-line doc, and every use
// is derived from that one declaration:
//   - Read:    the parser, with errors that name the field's dotted path and say what is wrong;
//   - Write:   the JSON of a value with every field (how stored specs echo their defaults);
//   - Schema:  the JSON Schema of the block (for the OpenAPI document);
//   - Docs:    one row per field, for the CLI's --help and the reference tables in docs/.
// A response record (a struct this service writes rather than reads, e.g. sim::Evaluation or the history
// row) is declared the same way, and its writers and schema come from that one declaration too:
//   - Write:        the reply's JSON object;
//   - RecordSchema: its JSON Schema for the OpenAPI document (every field required, no defaults);
//   - CsvHeader, AppendCsvRow: the same record as CSV (for flat records: one column per field).
// A record's figure that may be undefined (NaN) is a NumberOrNull: null in JSON, an empty CSV field. A
// record's member that some records have and others lack (not null: absent) is an OmittableObject: Write
// leaves its key out while it is unset, and RecordSchema does not list it as required.
// Defaults are the struct's default member initialisers: Schema and Docs read them from a
// default-constructed value (or from one the caller passes, where defaults depend on context).
// A field may also declare its summary (Summary): a short text template that a one-line summary of the
// block shows while the field is set, emitted into its schema as "x-summary" (e.g. the dashboard's
// condition text).
// A block may also declare, with each field, a fact of its own kind (a tag: Fields<S, Tag>, e.g. what a
// simulation field does to an evaluation, sim/field_effect.h): every adder then takes the field's Tag as
// its last argument, and a field declared without one does not compile.
//
// Example:
//   struct Episode { double settle_s = 5.0; double duration_s = 60.0; };
//   const base::Fields<Episode>& EpisodeFields() {
//     static const auto* fields = &(*new base::Fields<Episode>("Episode timing.")
//         ).Number("settle_s", &Episode::settle_s, 0.0, 600.0, "s", "settling time before control")
//          .Number("duration_s", &Episode::duration_s, 0.0, 3600.0, "s", "controlled time");
//     return *fields;
//   }
//   base::FieldErrors errors;
//   Episode e = EpisodeFields().Read(json, "episode", errors);   // errors.empty() when valid
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_set>
#include <utility>
#include <vector>

#include "base/demand.h"
#include "base/error.h"
#include "base/wire.h"

namespace base {

// Whether a read applies the declared ranges, lengths and array sizes (the limits of a request), or decodes
// a value read back from the store, accepted under the limits of its time: then only types, required
// fields, unknown keys, exact sizes and cross-field checks are judged, so that a limit tightened since
// never stops a stored job from resuming.
enum class Limits { kApply, kStored };

// The problems found in one input, in the order found, each (field, message) pair once, at most `cap`
// (further ones are counted in dropped()); and whether the reads reporting here apply limits. Thread
// safety: none.
class FieldErrors {
 public:
  explicit FieldErrors(size_t cap = 100, Limits limits = Limits::kApply) : cap_(cap), limits_(limits) {}
  bool applies_limits() const { return limits_ == Limits::kApply; }
  void Add(std::string field, std::string message) {
    ++added_;
    std::string key = field + '\0' + message;
    if (!seen_.insert(std::move(key)).second) return;
    if (list_.size() >= cap_) {
      ++dropped_;
      return;
    }
    list_.push_back({std::move(field), std::move(message)});
  }
  bool empty() const { return list_.empty(); }
  size_t size() const { return list_.size(); }
  size_t dropped() const { return dropped_; }
  // Every call of Add so far, repeats and dropped ones included: whether a read added a problem.
  size_t added() const { return added_; }
  const std::vector<FieldError>& list() const { return list_; }
  const FieldError& front() const { return list_.front(); }

 private:
  size_t cap_;
  Limits limits_;
  size_t dropped_ = 0;
  size_t added_ = 0;
  std::vector<FieldError> list_;
  std::unordered_set<std::string> seen_;
};

// kInvalidField naming every problem of `errors` (not empty).
inline Error InvalidFields(const FieldErrors& errors) { return InvalidFields(errors.list()); }

// The items one after the other, `separator` between them ("a, b, c"): every list of names in a message.
inline std::string Join(const std::vector<std::string>& items, std::string_view separator = ", ") {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += separator;
    out += items[i];
  }
  return out;
}

// The dotted path of `key` below `prefix` ("condition" + "noise" = "condition.noise").
// The largest integer a JSON reader that keeps numbers as doubles (JavaScript, jq 1.6) holds exactly,
// 2^53 - 1. An integer field whose range goes past it (the 64-bit seeds) also reads a string of decimal
// digits, "18446744073709551615", so that such clients can send it exactly.
inline constexpr uint64_t kMaxExactDouble = (uint64_t{1} << 53) - 1;
inline constexpr const char* kDecimalStringPattern = "^[0-9]{1,20}$";

// An unsigned 64-bit integer given as a JSON integer or a string of 1 to 20 decimal digits; none for
// anything else (a sign, a space, a fraction, a value past 2^64 - 1).
inline std::optional<uint64_t> DecimalUint64(const nlohmann::json& v) {
  if (v.is_number_unsigned()) return v.get<uint64_t>();
  if (v.is_number_integer()) {
    const int64_t i = v.get<int64_t>();
    return i < 0 ? std::nullopt : std::optional<uint64_t>(static_cast<uint64_t>(i));
  }
  if (!v.is_string()) return std::nullopt;
  const std::string& text = v.get_ref<const std::string&>();
  if (text.empty() || text.size() > 20 ||
      !std::ranges::all_of(text, [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  uint64_t x = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), x);
  if (error != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return x;
}

inline std::string FieldPath(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

// What a field documents of itself: one row of a reference table.
struct FieldDoc {
  std::string name;   // the key ("settle_s"); nested blocks give dotted names ("obstacles.radius_min_m")
  std::string type;   // "number", "integer", "boolean", "string", "object", "array", or "a | b"
  std::string unit;   // SI unit ("s", "m", "N/m") or "" for dimensionless
  std::string range;  // "[0, 600]", "one of: average, leniency", "" when any value of the type goes
  nlohmann::json default_value;  // the default (null when the field has none or is required)
  std::string doc;               // one line
  bool required = false;
  bool block = false;  // a nested block whose fields are rows of their own (its default is theirs)
};

// The tag of a block whose fields declare nothing beyond their JSON (most blocks).
struct NoTag {};

// The fields of a JSON object block read into a struct S, each with a Tag unless Tag is NoTag. Declared
// once (usually as a function-local static), then used read-only from any thread.
template <class S, class Tag = NoTag>
class Fields {
  // Whether the trailing arguments of an adder give the field's tag: none in a block without tags, exactly
  // one Tag in a block with them.
  template <class... Tags>
  static constexpr bool kTagArguments = std::is_same_v<Tag, NoTag>
                                            ? sizeof...(Tags) == 0
                                            : sizeof...(Tags) == 1 &&
                                                  (std::is_convertible_v<Tags, Tag> && ...);

 public:
  // How a custom field reads, writes and describes itself.
  using ReadFn =
      std::function<void(const nlohmann::json& value, const std::string& path, S& out, FieldErrors& errors)>;
  using WriteFn = std::function<nlohmann::json(const S& value)>;

  explicit Fields(std::string description = "") : description_(std::move(description)) {}

  // The max_items of an array without an upper bound on its length.
  static constexpr size_t kUnbounded = std::numeric_limits<size_t>::max();

  // A finite number in [min, max].
  template <class M, class... Tags>
  requires kTagArguments<Tags...> Fields& Number(const char* name, M S::*member, double min, double max,
                                                 const char* unit, const char* doc, Tags&&... tag) {
    Field f = Base(name, "number", unit, doc);
    f.range = NumberRange(min, max);
    f.schema = NumberSchema(min, max);
    f.read = [member, min, max](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (auto x = ReadNumber(v, path, min, max, e)) out.*member = *x;
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An optional finite number in [min, max]: null or absent means unset.
  template <class... Tags>
  requires kTagArguments<Tags...> Fields& OptionalNumber(const char* name, std::optional<double> S::*member,
                                                         double min, double max, const char* unit,
                                                         const char* doc, Tags&&... tag) {
    Field f = NullableNumberBase(name, min, max, unit, doc);
    f.read = [member, min, max](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (v.is_null()) {
        (out.*member).reset();
      } else if (auto x = ReadNumber(v, path, min, max, e)) {
        out.*member = *x;
      }
    };
    f.write = [member](const S& s) {
      return s.*member ? nlohmann::json(*(s.*member)) : nlohmann::json(nullptr);
    };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // A number that may be undefined, such as a record's figure over no values: written as null when it is
  // not finite (an empty field in CSV); reads null as NaN and anything else as Number does.
  template <class... Tags>
  requires kTagArguments<Tags...> Fields& NumberOrNull(const char* name, double S::*member, double min,
                                                       double max, const char* unit, const char* doc,
                                                       Tags&&... tag) {
    Field f = NullableNumberBase(name, min, max, unit, doc);
    f.read = [member, min, max](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (v.is_null()) {
        out.*member = std::numeric_limits<double>::quiet_NaN();
      } else if (auto x = ReadNumber(v, path, min, max, e)) {
        out.*member = *x;
      }
    };
    f.write = [member](const S& s) { return FiniteOrNull(s.*member); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // A JSON integer (not a float) in [min, max], into any integer member. A side at the limit of int64_t
  // is unbounded: the range and the schema leave it out ("at least 1").
  template <class M, class... Tags>
  requires kTagArguments<Tags...> Fields& Integer(const char* name, M S::*member, int64_t min, int64_t max,
                                                  const char* unit, const char* doc, Tags&&... tag) {
    Field f = Base(name, "integer", unit, doc);
    f.range = IntegerRange(min, max);
    f.schema = IntegerSchema(min, max);
    f.read = [member, min, max](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (auto x = ReadInteger(v, path, min, max, e)) out.*member = static_cast<M>(*x);
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An optional integer in [min, max] (unbounded sides as for Integer): null or absent means unset.
  template <class M, class... Tags>
  requires kTagArguments<Tags...> Fields& OptionalInteger(const char* name, std::optional<M> S::*member,
                                                          int64_t min, int64_t max, const char* unit,
                                                          const char* doc, Tags&&... tag) {
    // A bounded range past 2^53 (a layout seed) also reads decimal strings.
    const bool strings =
        max != std::numeric_limits<int64_t>::max() && max > 0 && static_cast<uint64_t>(max) > kMaxExactDouble;
    Field f = Base(name, strings ? "integer | string" : "integer", unit, doc);
    f.range = IntegerRange(min, max).empty() ? "or null" : IntegerRange(min, max) + " or null";
    f.schema = IntegerSchema(min, max);
    f.schema["type"] = {"integer", "null"};
    f.schema = WithDecimalString(std::move(f.schema), strings);
    f.read = [member, min, max, strings](const nlohmann::json& v, const std::string& path, S& out,
                                         FieldErrors& e) {
      if (v.is_null()) {
        (out.*member).reset();
      } else if (auto x = ReadIntegral<int64_t>(v, path, min, max, e, strings)) {
        out.*member = static_cast<M>(*x);
      }
    };
    f.write = [member](const S& s) {
      return s.*member ? nlohmann::json(*(s.*member)) : nlohmann::json(nullptr);
    };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  template <class... Tags>
  requires kTagArguments<Tags...> Fields& Bool(const char* name, bool S::*member, const char* doc,
                                               Tags&&... tag) {
    Field f = Base(name, "boolean", "", doc);
    f.schema = {{"type", "boolean"}};
    f.read = [member](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (!v.is_boolean()) return e.Add(path, "must be true or false");
      out.*member = v.get<bool>();
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // A string of at most max_length bytes (kUnbounded: of any length, e.g. a record's text).
  template <class... Tags>
  requires kTagArguments<Tags...> Fields& String(const char* name, std::string S::*member, size_t max_length,
                                                 const char* doc, Tags&&... tag) {
    Field f = StringBase(name, max_length, doc);
    f.read = [member, max_length](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (auto text = ReadString(v, path, max_length, "must be a string", e)) out.*member = std::move(*text);
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An optional string of at most max_length bytes (kUnbounded: of any length): null or absent means
  // unset.
  template <class... Tags>
  requires kTagArguments<Tags...> Fields& OptionalString(const char* name,
                                                         std::optional<std::string> S::*member,
                                                         size_t max_length, const char* doc, Tags&&... tag) {
    Field f = StringBase(name, max_length, doc);
    f.range = f.range.empty() ? "or null" : f.range + " or null";
    f.schema["type"] = {"string", "null"};
    f.read = [member, max_length](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (v.is_null()) return (out.*member).reset();
      if (auto text = ReadString(v, path, max_length, "must be a string or null", e))
        out.*member = std::move(*text);
    };
    f.write = [member](const S& s) {
      return s.*member ? nlohmann::json(*(s.*member)) : nlohmann::json(nullptr);
    };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // One of a fixed list of strings, into a member of type M: `values` pairs each name with its value.
  template <class M, class... Tags>
  requires kTagArguments<Tags...> Fields& Enum(const char* name, M S::*member,
                                               std::vector<std::pair<std::string, M>> values, const char* doc,
                                               Tags&&... tag) {
    Field f = Base(name, "string", "", doc);
    std::vector<std::string> names;
    for (const auto& [n, _] : values) names.push_back(n);
    f.range = "one of: " + Join(names);
    f.schema = {{"type", "string"}, {"enum", names}};
    f.read = [member, values, names](const nlohmann::json& v, const std::string& path, S& out,
                                     FieldErrors& e) {
      if (v.is_string()) {
        for (const auto& [n, value] : values) {
          if (v.get_ref<const std::string&>() == n) {
            out.*member = value;
            return;
          }
        }
      }
      e.Add(path, "must be one of " + Quoted(names));
    };
    f.write = [member, values](const S& s) {
      for (const auto& [n, value] : values) {
        if (s.*member == value) return nlohmann::json(n);
      }
      return nlohmann::json(nullptr);
    };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // A nested block, read by its own Fields.
  template <class M, class MTag, class... Tags>
  requires kTagArguments<Tags...> Fields& Object(const char* name, M S::*member,
                                                 const Fields<M, MTag>& fields, const char* doc,
                                                 Tags&&... tag) {
    Field f = Base(name, "object", "", doc);
    f.schema = fields.Schema(M{});
    f.record_schema = [&fields] { return fields.RecordSchema(); };
    f.nested = [&fields](const std::string& prefix) { return fields.Docs(M{}, prefix); };
    f.read = [member, &fields](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      out.*member = fields.Read(v, path, e, out.*member);
    };
    f.write = [member, &fields](const S& s) { return fields.Write(s.*member); };
    f.reset = [member](S& s) { s.*member = M{}; };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An optional nested block: null or absent means unset; a present block reads over M{}.
  template <class M, class MTag, class... Tags>
  requires kTagArguments<Tags...> Fields& OptionalObject(const char* name, std::optional<M> S::*member,
                                                         const Fields<M, MTag>& fields, const char* doc,
                                                         Tags&&... tag) {
    Field f = Base(name, "object", "", doc);
    f.range = "or null";
    f.schema = Nullable(fields.Schema(M{}));
    f.record_schema = [&fields] { return Nullable(fields.RecordSchema()); };
    f.nested = [&fields](const std::string& prefix) { return fields.Docs(M{}, prefix); };
    f.read = [member, &fields](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (v.is_null()) return (out.*member).reset();
      out.*member = fields.Read(v, path, e, M{});
    };
    f.write = [member, &fields](const S& s) {
      return s.*member ? fields.Write(*(s.*member)) : nlohmann::json(nullptr);
    };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An optional nested block that is absent, not null, while unset (a record's member that only some
  // records have, e.g. a learning curve): Write leaves the key out while unset, Schema gives it no
  // default, RecordSchema describes it as M's record (not nullable) and does not list it as required;
  // Read takes an absent key as unset and a present block over M{} (null is refused, as it is never
  // written).
  template <class M, class MTag, class... Tags>
  requires kTagArguments<Tags...> Fields& OmittableObject(const char* name, std::optional<M> S::*member,
                                                          const Fields<M, MTag>& fields, const char* doc,
                                                          Tags&&... tag) {
    Field f = Base(name, "object", "", doc);
    f.range = "or absent";
    f.schema = fields.Schema(M{});
    f.record_schema = [&fields] { return fields.RecordSchema(); };
    f.nested = [&fields](const std::string& prefix) { return fields.Docs(M{}, prefix); };
    f.read = [member, &fields](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      out.*member = fields.Read(v, path, e, M{});
    };
    f.write = [member, &fields](const S& s) {
      return s.*member ? fields.Write(*(s.*member)) : nlohmann::json(nullptr);
    };
    f.present = [member](const S& s) { return (s.*member).has_value(); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An unsigned integer in [0, max] (the whole uint64 range when max is UINT64_MAX).
  template <class M, class... Tags>
  requires(std::is_unsigned_v<M>&& kTagArguments<Tags...>) Fields& Unsigned(const char* name, M S::*member,
                                                                            uint64_t max, const char* unit,
                                                                            const char* doc, Tags&&... tag) {
    const bool strings = max > kMaxExactDouble;
    Field f = Base(name, strings ? "integer | string" : "integer", unit, doc);
    f.range = "[0, " + std::to_string(max) + "]";
    f.schema = WithDecimalString({{"type", "integer"}, {"minimum", 0}, {"maximum", max}}, strings);
    f.read = [member, max, strings](const nlohmann::json& v, const std::string& path, S& out,
                                    FieldErrors& e) {
      if (auto x = ReadIntegral<uint64_t>(v, path, 0, max, e, strings)) out.*member = static_cast<M>(*x);
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An array of [min_items, max_items] integers, each in [min, max] (unsigned element types read the
  // whole uint64 range); element errors name "name[i]".
  template <class M, class... Tags, class T = std::conditional_t<std::is_unsigned_v<M>, uint64_t, int64_t>>
  requires kTagArguments<Tags...> Fields& IntegerArray(const char* name, std::vector<M> S::*member,
                                                       std::type_identity_t<T> min,
                                                       std::type_identity_t<T> max, size_t min_items,
                                                       size_t max_items, const char* unit, const char* doc,
                                                       Tags&&... tag) {
    const bool strings = std::is_unsigned_v<T> && static_cast<uint64_t>(max) > kMaxExactDouble;
    Field f = Base(name, "array", unit, doc);
    f.range =
        ItemsRange(min_items, max_items) + " of [" + std::to_string(min) + ", " + std::to_string(max) + "]";
    f.schema =
        ArraySchema(WithDecimalString({{"type", "integer"}, {"minimum", min}, {"maximum", max}}, strings),
                    min_items, max_items);
    f.read = [=](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      ReadArray(v, path, min_items, max_items, strings ? "integers or decimal strings" : "integers", e,
                out.*member, [&](const nlohmann::json& x, const std::string& at) -> std::optional<M> {
                  if (auto i = ReadIntegral<T>(x, at, min, max, e, strings)) return static_cast<M>(*i);
                  return std::nullopt;
                });
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    f.reset = [member](S& s) { (s.*member).clear(); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An array of [min_items, max_items] finite numbers, each in [min, max].
  template <class... Tags>
  requires kTagArguments<Tags...> Fields& NumberArray(const char* name, std::vector<double> S::*member,
                                                      double min, double max, size_t min_items,
                                                      size_t max_items, const char* unit, const char* doc,
                                                      Tags&&... tag) {
    Field f = Base(name, "array", unit, doc);
    const std::string range = NumberRange(min, max);
    f.range = ItemsRange(min_items, max_items) + (range.empty() ? " numbers" : " of " + range);
    f.schema = ArraySchema(NumberSchema(min, max), min_items, max_items);
    f.read = [=](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      ReadArray(
          v, path, min_items, max_items, "numbers", e, out.*member,
          [&](const nlohmann::json& x, const std::string& at) { return ReadNumber(x, at, min, max, e); });
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    f.reset = [member](S& s) { (s.*member).clear(); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // An array of [min_items, max_items] blocks, each read by `fields` over M{}; errors name "name[i].key".
  template <class M, class MTag, class... Tags>
  requires kTagArguments<Tags...> Fields& ObjectArray(const char* name, std::vector<M> S::*member,
                                                      const Fields<M, MTag>& fields, size_t min_items,
                                                      size_t max_items, const char* doc, Tags&&... tag) {
    Field f = Base(name, "array", "", doc);
    f.range = ItemsRange(min_items, max_items);
    f.schema = ArraySchema(fields.Schema(M{}), min_items, max_items);
    f.record_schema = [&fields, min_items, max_items] {
      return ArraySchema(fields.RecordSchema(), min_items, max_items);
    };
    f.nested = [&fields](const std::string& prefix) { return fields.Docs(M{}, prefix + "[]"); };
    f.read = [=, &fields](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      ReadArray(v, path, min_items, max_items, "objects", e, out.*member,
                [&](const nlohmann::json& x, const std::string& at) -> std::optional<M> {
                  const size_t before = e.added();
                  M m = fields.Read(x, at, e);
                  if (e.added() != before) return std::nullopt;
                  return m;
                });
    };
    f.write = [member, &fields](const S& s) {
      nlohmann::json a = nlohmann::json::array();
      for (const M& m : s.*member) a.push_back(fields.Write(m));
      return a;
    };
    f.reset = [member](S& s) { (s.*member).clear(); };
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // The fields of another block M, declared once, inline at this level, read into `member` (with M's
  // cross-field checks). Only into a block without tags (M's tags, if any, are about M).
  template <class M, class MTag>
  Fields& Embed(M S::*member, const Fields<M, MTag>& fields) {
    static_assert(std::is_same_v<Tag, NoTag>, "Fields::Embed: the fields of M would have no tag here");
    for (const typename Fields<M, MTag>::Field& g : fields.fields_) {
      Field f;
      f.name = g.name;
      f.type = g.type;
      f.unit = g.unit;
      f.range = g.range;
      f.doc = g.doc;
      f.required = g.required;
      f.schema = g.schema;
      f.record_schema = g.record_schema;
      f.nested = g.nested;
      f.summary = g.summary;
      f.read = [member, read = g.read](const nlohmann::json& v, const std::string& path, S& out,
                                       FieldErrors& e) { read(v, path, out.*member, e); };
      f.write = [member, write = g.write](const S& s) { return write(s.*member); };
      if (g.reset) f.reset = [member, reset = g.reset](S& s) { reset(s.*member); };
      if (g.present) f.present = [member, present = g.present](const S& s) { return present(s.*member); };
      Add(std::move(f));
    }
    for (const auto& check : fields.checks_) {
      checks_.push_back({check.reads, [member, check = check.check](const S& s, const std::string& prefix,
                                                                    FieldErrors& errors) {
                           check(s.*member, prefix, errors);
                         }});
    }
    return *this;
  }

  // Anything else (arrays, shorthands, unions): the caller reads, writes and describes it. `schema` is
  // the field's JSON Schema (without description and default, which are added), `type` and `range` its
  // row in the docs.
  template <class... Tags>
  requires kTagArguments<Tags...> Fields& Custom(const char* name, const char* type, const char* range,
                                                 nlohmann::json schema, ReadFn read, WriteFn write,
                                                 const char* unit, const char* doc, Tags&&... tag) {
    Field f = Base(name, type, unit, doc);
    f.range = range;
    f.schema = std::move(schema);
    f.read = std::move(read);
    f.write = std::move(write);
    return Add(std::move(f), std::forward<Tags>(tag)...);
  }

  // Marks the last declared field as required: a block without it is refused.
  Fields& Required() {
    fields_.back().required = true;
    return *this;
  }

  // Declares the summary of the last declared field: the text that a one-line summary of a value of the
  // block shows while the field is set (present, not null, not an empty array and not at its default),
  // emitted as the field's "x-summary" in Schema. In `text`, "{}" stands for the field's value (an array's
  // items joined by ","), "{key}" for `key` of the field's value when that is an object, else for the
  // block's field `key` (absent: its default). "" declares that summaries do not show the field (it may
  // appear in another field's text); a field declared without Summary says nothing either way. A summary
  // shows the fields in the order declared: the block's schema lists them as "x-summary-order".
  Fields& Summary(std::string text) {
    fields_.back().summary = std::move(text);
    return *this;
  }

  // Marks the last declared field (an Object or an array) as accepting null, read as its type's default
  // (M{}, an empty array).
  Fields& Nullable() {
    Field& f = fields_.back();
    BASE_DEMAND_MSG(f.reset, "Fields::Nullable: field " + f.name + " has no empty value");
    f.nullable = true;
    f.schema = Nullable(std::move(f.schema));
    if (f.record_schema) f.record_schema = [inner = std::move(f.record_schema)] { return Nullable(inner()); };
    f.range = f.range.empty() ? "or null" : f.range + " or null";
    return *this;
  }

  // Marks the last declared field as the block's preset: a read of an object that gives the field starts
  // from `resolve(its value)` (the preset's values of every field) instead of its defaults, so that the
  // object's other keys override the preset's values; a value `resolve` does not know (nullopt) starts
  // from the defaults and the field's own read reports it.
  using PresetFn = std::function<std::optional<S>(const nlohmann::json& value)>;
  Fields& Preset(PresetFn resolve) {
    preset_name_ = fields_.back().name;
    preset_ = std::move(resolve);
    return *this;
  }

  // A string shorthand for the whole block: Read hands a string to `parse` (which reports its own
  // errors at `path`), and the schema becomes "the object or a string described by string_schema".
  using ShorthandFn = std::function<S(const std::string& text, const std::string& path, FieldErrors& errors)>;
  Fields& Shorthand(ShorthandFn parse, nlohmann::json string_schema) {
    shorthand_ = std::move(parse);
    string_schema_ = std::move(string_schema);
    return *this;
  }

  // A cross-field check, run after a read of the block that found no error at all; it reports at
  // `prefix`-based paths. A check is judged on the values given (over the defaults of the fields not
  // given), never on a default standing in for a value that was refused.
  using CheckFn = std::function<void(const S& value, const std::string& prefix, FieldErrors& errors)>;
  Fields& Check(CheckFn check) {
    checks_.push_back({{}, std::move(check)});
    return *this;
  }
  // A cross-field check of the declared fields `reads` only: run after every read of the block in
  // which none of them was refused (other fields of the block may have been), so that a bad value
  // elsewhere does not hide it.
  Fields& Check(std::vector<std::string> reads, CheckFn check) {
    for (const std::string& name : reads) BASE_DEMAND_MSG(Has(name), "Fields::Check: no field " + name);
    BASE_DEMAND_MSG(!reads.empty(), "Fields::Check: a check reads at least one field");
    checks_.push_back({std::move(reads), std::move(check)});
    return *this;
  }

  // At least one of the declared fields `names` must be given (a block of optional fields that is
  // empty otherwise, e.g. what to add to a budget): Read names the first when none is present, and the
  // schema says the same with an anyOf of requireds.
  Fields& AtLeastOneOf(std::vector<std::string> names) {
    for (const std::string& name : names)
      BASE_DEMAND_MSG(Has(name), "Fields::AtLeastOneOf: no field " + name);
    at_least_one_of_ = std::move(names);
    return *this;
  }

  // Reads the JSON object `j` (at dotted path `prefix`) into a copy of `defaults`: every present field is
  // checked and set, absent ones keep their default, unknown keys and a non-object are refused. Every
  // problem goes to `errors`; the returned value is meaningful only when none was added.
  S Read(const nlohmann::json& j, const std::string& prefix, FieldErrors& errors, S defaults = S{}) const {
    if (shorthand_ && j.is_string()) return shorthand_(j.get<std::string>(), prefix, errors);
    if (!j.is_object()) {
      errors.Add(prefix, shorthand_ ? "must be an object or a string" : "must be an object");
      return defaults;
    }
    if (preset_) {
      if (const auto it = j.find(preset_name_); it != j.end()) {
        if (std::optional<S> preset = preset_(*it)) defaults = std::move(*preset);
      }
    }
    const size_t before = errors.added();
    std::vector<std::string> refused;  // the fields with an error, for the checks that read them
    for (const Field& f : fields_) {
      const auto it = j.find(f.name);
      if (it == j.end()) {
        if (f.required) {
          errors.Add(FieldPath(prefix, f.name), "is required");
          refused.push_back(f.name);
        }
        continue;
      }
      if (f.nullable && it->is_null()) {
        f.reset(defaults);
        continue;
      }
      const size_t field_before = errors.added();
      f.read(*it, FieldPath(prefix, f.name), defaults, errors);
      if (errors.added() != field_before) refused.push_back(f.name);
    }
    for (const auto& [key, _] : j.items()) {
      if (!Has(key)) errors.Add(FieldPath(prefix, key), "is not a known field; known: " + Join(Names()));
    }
    if (!at_least_one_of_.empty() &&
        std::none_of(at_least_one_of_.begin(), at_least_one_of_.end(),
                     [&](const std::string& name) { return j.contains(name); })) {
      const std::vector<std::string> others(at_least_one_of_.begin() + 1, at_least_one_of_.end());
      errors.Add(FieldPath(prefix, at_least_one_of_.front()),
                 "is required" + (others.empty() ? std::string() : ", unless " + Join(others) + " is given"));
    }
    const bool clean = errors.added() == before;
    for (const CrossCheck& check : checks_) {
      const bool reads_refused =
          std::any_of(check.reads.begin(), check.reads.end(), [&](const std::string& n) {
            return std::find(refused.begin(), refused.end(), n) != refused.end();
          });
      if (check.reads.empty() ? clean : !reads_refused) check.check(defaults, prefix, errors);
    }
    return defaults;
  }

  // The JSON object of `value` with every field (but an OmittableObject that is unset).
  nlohmann::json Write(const S& value) const {
    nlohmann::json j = nlohmann::json::object();
    for (const Field& f : fields_) {
      if (!f.present || f.present(value)) j[f.name] = f.write(value);
    }
    return j;
  }

  // The JSON Schema of the block, with the defaults of `defaults`.
  nlohmann::json Schema(const S& defaults = S{}) const {
    nlohmann::json properties = nlohmann::json::object();
    nlohmann::json required = nlohmann::json::array();
    nlohmann::json summary_order = nlohmann::json::array();
    for (const Field& f : fields_) {
      nlohmann::json p = f.schema;
      p["description"] = Describe(f);
      if (!f.required && !f.present) p["default"] = f.write(defaults);
      if (f.summary) p["x-summary"] = *f.summary;
      if (f.summary && !f.summary->empty()) summary_order.push_back(f.name);
      properties[f.name] = std::move(p);
      if (f.required) required.push_back(f.name);
    }
    nlohmann::json schema = {{"type", "object"}, {"additionalProperties", false}, {"properties", properties}};
    if (!required.empty()) schema["required"] = required;
    // A JSON object's keys have no order: the order of the summaries is a list of its own.
    if (!summary_order.empty()) schema["x-summary-order"] = summary_order;
    for (const std::string& name : at_least_one_of_) schema["anyOf"].push_back({{"required", {name}}});
    if (shorthand_) schema = {{"oneOf", {std::move(schema), string_schema_}}};
    if (!description_.empty()) schema["description"] = description_;
    return schema;
  }

  // The JSON Schema of the block as a record this service writes (Write) rather than reads: every field
  // is always present (required; a nullable or optional one may be null) but an OmittableObject (not
  // required, never null), none has a default, keys not
  // declared are refused, and a nested block (Object, OptionalObject, ObjectArray) is described as a
  // record too. Summaries and the alternatives of a read (AtLeastOneOf, Shorthand) are about requests and
  // are left out.
  nlohmann::json RecordSchema() const {
    nlohmann::json properties = nlohmann::json::object();
    nlohmann::json required = nlohmann::json::array();
    for (const Field& f : fields_) {
      nlohmann::json p = f.record_schema ? f.record_schema() : f.schema;
      p["description"] = Describe(f);
      properties[f.name] = std::move(p);
      if (!f.present) required.push_back(f.name);
    }
    nlohmann::json schema = {{"type", "object"},
                             {"additionalProperties", false},
                             {"properties", std::move(properties)},
                             {"required", std::move(required)}};
    if (!description_.empty()) schema["description"] = description_;
    return schema;
  }

  // The CSV header line of the block as a record: the declared keys, in order, comma-separated, ending
  // in a line break.
  std::string CsvHeader() const { return base::Join(Names(), ",") + "\n"; }

  // Appends `value` as one CSV line (ending in a line break) to `out`: each field's JSON (what Write
  // gives it) as a CsvCell (base/wire.h), in declared order: numbers in the shortest text that reads back
  // exactly, integers as integers, null (a NumberOrNull that is not finite, an unset optional) an empty
  // field. For flat records: a field whose JSON is an object or an array is an empty field too.
  void AppendCsvRow(const S& value, std::string& out) const {
    for (const Field& f : fields_) {
      if (&f != &fields_.front()) out += ',';
      out += CsvCell(f.write(value));
    }
    out += '\n';
  }

  // One row per field (nested blocks expanded below their row), with the defaults of `defaults`; names
  // below `prefix`.
  std::vector<FieldDoc> Docs(const S& defaults = S{}, const std::string& prefix = "") const {
    std::vector<FieldDoc> rows;
    for (const Field& f : fields_) {
      const nlohmann::json def = f.required ? nlohmann::json(nullptr) : f.write(defaults);
      rows.push_back({FieldPath(prefix, f.name), f.type, f.unit, f.range, def, f.doc, f.required,
                      f.nested && !def.is_null()});
      if (f.nested) {
        for (FieldDoc& row : f.nested(FieldPath(prefix, f.name))) rows.push_back(std::move(row));
      }
    }
    return rows;
  }

  // The declared keys, in order.
  std::vector<std::string> Names() const {
    std::vector<std::string> names;
    for (const Field& f : fields_) names.push_back(f.name);
    return names;
  }
  bool Has(const std::string& key) const {
    for (const Field& f : fields_) {
      if (f.name == key) return true;
    }
    return false;
  }
  const std::string& description() const { return description_; }

  // Each declared field of a block with tags, in order: fn(name, tag, write), where write(value) is the
  // field's JSON in a value of the block.
  template <class Fn>
  requires(!std::is_same_v<Tag, NoTag>) void ForEachTag(Fn&& fn) const {
    for (const Field& f : fields_) fn(f.name, *f.tag, f.write);
  }

  // The shared checks, for custom fields: a finite number in [min, max], an integer in [min, max].
  static std::optional<double> ReadNumber(const nlohmann::json& v, const std::string& path, double min,
                                          double max, FieldErrors& e) {
    if (!v.is_number()) {
      e.Add(path, "must be a number");
      return std::nullopt;
    }
    const double x = v.get<double>();
    if (!std::isfinite(x) || (e.applies_limits() && (x < min || x > max))) {
      const std::string range = NumberRange(min, max);
      e.Add(path, "must be " +
                      (range.empty()     ? "finite"
                       : range[0] == '[' ? "in " + range
                                         : range) +
                      ", got " + v.dump());
      return std::nullopt;
    }
    return x;
  }
  static std::optional<int64_t> ReadInteger(const nlohmann::json& v, const std::string& path, int64_t min,
                                            int64_t max, FieldErrors& e) {
    return ReadIntegral<int64_t>(v, path, min, max, e);
  }
  // A JSON integer in [min, max] as T (int64_t or uint64_t); integers outside T's range are out of range.
  // With `strings`, a string of decimal digits (DecimalUint64) reads as the integer it spells.
  template <class T>
  static std::optional<T> ReadIntegral(const nlohmann::json& v, const std::string& path, T min, T max,
                                       FieldErrors& e, bool strings = false) {
    if (strings && v.is_string()) {
      const std::optional<uint64_t> u = DecimalUint64(v);
      if (!u) {
        e.Add(path, "must be an integer or a string of decimal digits, got " + v.dump());
        return std::nullopt;
      }
      return ReadIntegral<T>(nlohmann::json(*u), path, min, max, e);
    }
    if (!v.is_number_integer()) {
      e.Add(path, strings ? "must be an integer or a string of decimal digits" : "must be an integer");
      return std::nullopt;
    }
    bool in_range;
    T x{};
    if (v.is_number_unsigned()) {
      const uint64_t u = v.get<uint64_t>();
      in_range = std::in_range<T>(u);
      x = static_cast<T>(u);
    } else {
      const int64_t i = v.get<int64_t>();
      in_range = std::in_range<T>(i);
      x = static_cast<T>(i);
    }
    if (e.applies_limits()) in_range = in_range && x >= min && x <= max;
    if (!in_range) {
      e.Add(path, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + v.dump());
      return std::nullopt;
    }
    return x;
  }

 private:
  template <class, class>
  friend class Fields;

  struct Field {
    std::string name, type, unit, range, doc;
    bool required = false;
    bool nullable = false;
    nlohmann::json schema;
    // A nested block's schema as a record (its fields required, no defaults), for RecordSchema; unset for
    // a field that nests no block.
    std::function<nlohmann::json()> record_schema;
    ReadFn read;
    WriteFn write;
    std::function<void(S&)> reset;  // sets the empty value (null reads as it), if the field has one
    // Whether Write gives the field; set only for an OmittableObject (none: it always does), which is
    // also what makes it not required in a record and without a default.
    std::function<bool(const S&)> present;
    std::function<std::vector<FieldDoc>(const std::string&)> nested;
    std::optional<std::string> summary;  // its summary template (Summary); "": summaries omit it
    std::optional<Tag> tag;  // always set (optional only because a Tag need not be default-constructible)
  };

  // "[min, max]", with an unbounded side (the largest finite double) left out; "" when both are.
  static std::string NumberRange(double min, double max) {
    constexpr double kBig = std::numeric_limits<double>::max();
    if (min <= -kBig && max >= kBig) return "";
    if (min <= -kBig) return "at most " + ShortestNumber(max);
    if (max >= kBig) return "at least " + ShortestNumber(min);
    return "[" + ShortestNumber(min) + ", " + ShortestNumber(max) + "]";
  }
  // "[min, max]", "at least min", "at most max" or "", a side at the limit of int64_t left out.
  static std::string IntegerRange(int64_t min, int64_t max) {
    constexpr int64_t kLow = std::numeric_limits<int64_t>::min(), kHigh = std::numeric_limits<int64_t>::max();
    if (min == kLow && max == kHigh) return "";
    if (min == kLow) return "at most " + std::to_string(max);
    if (max == kHigh) return "at least " + std::to_string(min);
    return "[" + std::to_string(min) + ", " + std::to_string(max) + "]";
  }
  // An integer's schema, or with `strings` either it or a string of decimal digits.
  static nlohmann::json WithDecimalString(nlohmann::json integer, bool strings) {
    if (!strings) return integer;
    return {{"anyOf", {std::move(integer), {{"type", "string"}, {"pattern", kDecimalStringPattern}}}}};
  }
  static nlohmann::json IntegerSchema(int64_t min, int64_t max) {
    nlohmann::json schema = {{"type", "integer"}};
    if (min > std::numeric_limits<int64_t>::min()) schema["minimum"] = min;
    if (max < std::numeric_limits<int64_t>::max()) schema["maximum"] = max;
    return schema;
  }
  static nlohmann::json NumberSchema(double min, double max) {
    constexpr double kBig = std::numeric_limits<double>::max();
    nlohmann::json schema = {{"type", "number"}};
    if (min > -kBig) schema["minimum"] = min;
    if (max < kBig) schema["maximum"] = max;
    return schema;
  }
  // "24 items", "1 to 1000 items", "any number of items" (max_items = kUnbounded).
  static std::string ItemCount(size_t min_items, size_t max_items) {
    if (max_items == kUnbounded)
      return min_items == 0 ? "any number of" : "at least " + std::to_string(min_items);
    if (min_items == max_items) return std::to_string(min_items);
    return std::to_string(min_items) + " to " + std::to_string(max_items);
  }
  static std::string ItemsRange(size_t min_items, size_t max_items) {
    return ItemCount(min_items, max_items) + " items";
  }
  static nlohmann::json ArraySchema(nlohmann::json items, size_t min_items, size_t max_items) {
    nlohmann::json schema = {{"type", "array"}, {"items", std::move(items)}, {"minItems", min_items}};
    if (max_items != kUnbounded) schema["maxItems"] = max_items;
    return schema;
  }
  // The schema that also admits null.
  static nlohmann::json Nullable(nlohmann::json schema) {
    if (schema.contains("type") && schema["type"].is_string()) {
      // Built step by step: clang 14 leaks the old value in `schema["type"] = {schema["type"], ...}`.
      nlohmann::json types = nlohmann::json::array();
      types.push_back(schema["type"].get<std::string>());
      types.push_back("null");
      schema["type"] = std::move(types);
      return schema;
    }
    return {{"oneOf", {std::move(schema), {{"type", "null"}}}}};
  }
  // Reads an array of [min_items, max_items] elements with `element` (nullopt after reporting at
  // "path[i]") into `out`; `what` names the elements in the size message.
  template <class M, class Element>
  static void ReadArray(const nlohmann::json& v, const std::string& path, size_t min_items, size_t max_items,
                        const char* what, FieldErrors& e, std::vector<M>& out, Element element) {
    // An exact size is the value's shape, judged on stored values too; a range of sizes is a limit.
    const bool sized = e.applies_limits() || min_items == max_items;
    if (!v.is_array() || (sized && (v.size() < min_items || v.size() > max_items))) {
      return e.Add(path, "must be an array of " + ItemCount(min_items, max_items) + " " + what);
    }
    std::vector<M> items;
    bool ok = true;
    for (size_t i = 0; i < v.size(); ++i) {
      if (auto x = element(v[i], path + "[" + std::to_string(i) + "]")) {
        items.push_back(std::move(*x));
      } else {
        ok = false;
      }
    }
    if (ok) out = std::move(items);
  }

  // A string field of at most max_length bytes (kUnbounded: any): its range text and schema (String,
  // OptionalString).
  static Field StringBase(const char* name, size_t max_length, const char* doc) {
    Field f = Base(name, "string", "", doc);
    f.range = max_length == kUnbounded ? "" : "at most " + std::to_string(max_length) + " bytes";
    f.schema = {{"type", "string"}};
    if (max_length != kUnbounded) f.schema["maxLength"] = max_length;
    return f;
  }
  // The text of `v` at `path`, or nothing with its error: `not_string` when it is not a string, its length
  // when past max_length (only where the reads apply limits).
  static std::optional<std::string> ReadString(const nlohmann::json& v, const std::string& path,
                                               size_t max_length, const char* not_string, FieldErrors& e) {
    if (!v.is_string()) {
      e.Add(path, not_string);
      return std::nullopt;
    }
    if (e.applies_limits() && v.get_ref<const std::string&>().size() > max_length) {
      e.Add(path, "must be at most " + std::to_string(max_length) + " bytes");
      return std::nullopt;
    }
    return v.get<std::string>();
  }
  // A number field in [min, max] that may be null: its range text and schema (OptionalNumber, NumberOrNull).
  static Field NullableNumberBase(const char* name, double min, double max, const char* unit,
                                  const char* doc) {
    Field f = Base(name, "number", unit, doc);
    f.range = NumberRange(min, max).empty() ? "or null" : NumberRange(min, max) + " or null";
    f.schema = NumberSchema(min, max);
    f.schema["type"] = {"number", "null"};
    return f;
  }
  static Field Base(const char* name, const char* type, const char* unit, const char* doc) {
    Field f;
    f.name = name;
    f.type = type;
    f.unit = unit;
    f.doc = doc;
    return f;
  }
  template <class... Tags>
  Fields& Add(Field f, Tags&&... tag) {
    f.tag.emplace(std::forward<Tags>(tag)...);
    fields_.push_back(std::move(f));
    return *this;
  }
  static std::string Describe(const Field& f) { return f.unit.empty() ? f.doc : f.doc + " [" + f.unit + "]"; }
  static std::string Join(const std::vector<std::string>& items) { return base::Join(items); }
  static std::string Quoted(const std::vector<std::string>& items) {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "\"" : ", \"") + item + "\"";
    return out;
  }

  std::string description_;
  std::vector<Field> fields_;
  std::string preset_name_;
  PresetFn preset_;
  ShorthandFn shorthand_;
  nlohmann::json string_schema_;
  struct CrossCheck {
    std::vector<std::string> reads;  // empty: every field (run only on a block read without error)
    CheckFn check;
  };
  std::vector<CrossCheck> checks_;
  std::vector<std::string> at_least_one_of_;
};

// A markdown reference table of `rows` (| field | type | unit | range | default | description |), the
// same one docs/ and the CLI's --help show.
inline std::string MarkdownTable(const std::vector<FieldDoc>& rows) {
  std::string out = "| field | type | unit | range | default | description |\n|---|---|---|---|---|---|\n";
  for (const FieldDoc& r : rows) {
    const std::string def = r.required                  ? "required"
                            : r.block                   ? "(its fields)"
                            : r.default_value.is_null() ? "null"
                                                        : r.default_value.dump();
    out += "| `" + r.name + "` | " + r.type + " | " + r.unit + " | " + r.range + " | " + def + " | " + r.doc +
           " |\n";
  }
  return out;
}

// A plain-text listing of `rows` for a terminal (--help): "  name  type [unit] range (default X)  doc".
inline std::string TextTable(const std::vector<FieldDoc>& rows) {
  size_t width = 0;
  for (const FieldDoc& r : rows) width = std::max(width, r.name.size());
  std::string out;
  for (const FieldDoc& r : rows) {
    std::string line = "  " + r.name + std::string(width - r.name.size() + 2, ' ') + r.type;
    if (!r.unit.empty()) line += " [" + r.unit + "]";
    if (!r.range.empty()) line += " " + r.range;
    line += r.required ? " (required)" : r.block ? "" : " (default " + r.default_value.dump() + ")";
    out += line + "\n" + std::string(width + 4, ' ') + r.doc + "\n";
  }
  return out;
}

}  // namespace base
