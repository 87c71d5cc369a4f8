// Declarative JSON blocks: each block of a spec (condition, episode, an algorithm's config, the job
// spec) declares its fields once, with name, type, unit, range, default and a one-line doc, and every use
// is derived from that one declaration:
//   - Read:    the parser, with errors that name the field's dotted path and say what is wrong;
//   - Write:   the JSON of a value with every field (how stored specs echo their defaults);
//   - Schema:  the JSON Schema of the block (for the OpenAPI document);
//   - Docs:    one row per field, for the CLI's --help and the reference tables in docs/.
// Defaults are the struct's default member initialisers: Schema and Docs read them from a
// default-constructed value (or from one the caller passes, where defaults depend on context).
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
#include <unordered_set>
#include <utility>
#include <vector>

namespace base {

// One offending input value: `field` is its dotted path ("algorithm.samples"), `message` says why.
struct FieldError {
  std::string field;
  std::string message;
  friend bool operator==(const FieldError&, const FieldError&) = default;
};

// The problems found in one input, in the order found, each (field, message) pair once, at most `cap`
// (further ones are counted in dropped()). Thread safety: none.
class FieldErrors {
 public:
  explicit FieldErrors(size_t cap = 100) : cap_(cap) {}
  void Add(std::string field, std::string message) {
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
  const std::vector<FieldError>& list() const { return list_; }
  const FieldError& front() const { return list_.front(); }

 private:
  size_t cap_;
  size_t dropped_ = 0;
  std::vector<FieldError> list_;
  std::unordered_set<std::string> seen_;
};

// The dotted path of `key` below `prefix` ("condition" + "noise" = "condition.noise").
inline std::string FieldPath(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

// The shortest text that reads back as the same double ("0.1", "1e-05", "inf").
inline std::string ShortestNumber(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, x).ptr;
  return std::string(buffer, end);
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
};

// The fields of a JSON object block read into a struct S. Declared once (usually as a function-local
// static), then used read-only from any thread.
template <class S>
class Fields {
 public:
  // How a custom field reads, writes and describes itself.
  using ReadFn =
      std::function<void(const nlohmann::json& value, const std::string& path, S& out, FieldErrors& errors)>;
  using WriteFn = std::function<nlohmann::json(const S& value)>;

  explicit Fields(std::string description = "") : description_(std::move(description)) {}

  // A finite number in [min, max].
  template <class M>
  Fields& Number(const char* name, M S::*member, double min, double max, const char* unit, const char* doc) {
    Field f = Base(name, "number", unit, doc);
    f.range = "[" + ShortestNumber(min) + ", " + ShortestNumber(max) + "]";
    f.schema = {{"type", "number"}, {"minimum", min}, {"maximum", max}};
    f.read = [member, min, max](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (auto x = ReadNumber(v, path, min, max, e)) out.*member = *x;
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f));
  }

  // An optional finite number in [min, max]: null or absent means unset.
  Fields& OptionalNumber(const char* name, std::optional<double> S::*member, double min, double max,
                         const char* unit, const char* doc) {
    Field f = Base(name, "number", unit, doc);
    f.range = "[" + ShortestNumber(min) + ", " + ShortestNumber(max) + "] or null";
    f.schema = {{"type", {"number", "null"}}, {"minimum", min}, {"maximum", max}};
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
    return Add(std::move(f));
  }

  // A JSON integer (not a float) in [min, max], into any integer member.
  template <class M>
  Fields& Integer(const char* name, M S::*member, int64_t min, int64_t max, const char* unit,
                  const char* doc) {
    Field f = Base(name, "integer", unit, doc);
    f.range = "[" + std::to_string(min) + ", " + std::to_string(max) + "]";
    f.schema = {{"type", "integer"}, {"minimum", min}, {"maximum", max}};
    f.read = [member, min, max](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (auto x = ReadInteger(v, path, min, max, e)) out.*member = static_cast<M>(*x);
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f));
  }

  // An optional integer in [min, max]: null or absent means unset.
  template <class M>
  Fields& OptionalInteger(const char* name, std::optional<M> S::*member, int64_t min, int64_t max,
                          const char* unit, const char* doc) {
    Field f = Base(name, "integer", unit, doc);
    f.range = "[" + std::to_string(min) + ", " + std::to_string(max) + "] or null";
    f.schema = {{"type", {"integer", "null"}}, {"minimum", min}, {"maximum", max}};
    f.read = [member, min, max](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (v.is_null()) {
        (out.*member).reset();
      } else if (auto x = ReadInteger(v, path, min, max, e)) {
        out.*member = static_cast<M>(*x);
      }
    };
    f.write = [member](const S& s) {
      return s.*member ? nlohmann::json(*(s.*member)) : nlohmann::json(nullptr);
    };
    return Add(std::move(f));
  }

  Fields& Bool(const char* name, bool S::*member, const char* doc) {
    Field f = Base(name, "boolean", "", doc);
    f.schema = {{"type", "boolean"}};
    f.read = [member](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (!v.is_boolean()) return e.Add(path, "must be true or false");
      out.*member = v.get<bool>();
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f));
  }

  // A string of at most max_length bytes.
  Fields& String(const char* name, std::string S::*member, size_t max_length, const char* doc) {
    Field f = Base(name, "string", "", doc);
    f.range = "at most " + std::to_string(max_length) + " bytes";
    f.schema = {{"type", "string"}, {"maxLength", max_length}};
    f.read = [member, max_length](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      if (!v.is_string()) return e.Add(path, "must be a string");
      if (v.get_ref<const std::string&>().size() > max_length) {
        return e.Add(path, "must be at most " + std::to_string(max_length) + " bytes");
      }
      out.*member = v.get<std::string>();
    };
    f.write = [member](const S& s) { return nlohmann::json(s.*member); };
    return Add(std::move(f));
  }

  // One of a fixed list of strings, into a member of type M: `values` pairs each name with its value.
  template <class M>
  Fields& Enum(const char* name, M S::*member, std::vector<std::pair<std::string, M>> values,
               const char* doc) {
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
    return Add(std::move(f));
  }

  // A nested block, read by its own Fields.
  template <class M>
  Fields& Object(const char* name, M S::*member, const Fields<M>& fields, const char* doc) {
    Field f = Base(name, "object", "", doc);
    f.schema = fields.Schema(M{});
    f.nested = [&fields](const std::string& prefix) { return fields.Docs(M{}, prefix); };
    f.read = [member, &fields](const nlohmann::json& v, const std::string& path, S& out, FieldErrors& e) {
      out.*member = fields.Read(v, path, e, out.*member);
    };
    f.write = [member, &fields](const S& s) { return fields.Write(s.*member); };
    return Add(std::move(f));
  }

  // Anything else (arrays, shorthands, unions): the caller reads, writes and describes it. `schema` is
  // the field's JSON Schema (without description and default, which are added), `type` and `range` its
  // row in the docs.
  Fields& Custom(const char* name, const char* type, const char* range, nlohmann::json schema, ReadFn read,
                 WriteFn write, const char* unit, const char* doc) {
    Field f = Base(name, type, unit, doc);
    f.range = range;
    f.schema = std::move(schema);
    f.read = std::move(read);
    f.write = std::move(write);
    return Add(std::move(f));
  }

  // Marks the last declared field as required: a block without it is refused.
  Fields& Required() {
    fields_.back().required = true;
    return *this;
  }

  // Reads the JSON object `j` (at dotted path `prefix`) into a copy of `defaults`: every present field is
  // checked and set, absent ones keep their default, unknown keys and a non-object are refused. Every
  // problem goes to `errors`; the returned value is meaningful only when none was added.
  S Read(const nlohmann::json& j, const std::string& prefix, FieldErrors& errors, S defaults = S{}) const {
    if (!j.is_object()) {
      errors.Add(prefix, "must be an object");
      return defaults;
    }
    for (const Field& f : fields_) {
      const auto it = j.find(f.name);
      if (it == j.end()) {
        if (f.required) errors.Add(FieldPath(prefix, f.name), "is required");
        continue;
      }
      f.read(*it, FieldPath(prefix, f.name), defaults, errors);
    }
    for (const auto& [key, _] : j.items()) {
      if (!Has(key)) errors.Add(FieldPath(prefix, key), "is not a known field; known: " + Join(Names()));
    }
    return defaults;
  }

  // The JSON object of `value` with every field.
  nlohmann::json Write(const S& value) const {
    nlohmann::json j = nlohmann::json::object();
    for (const Field& f : fields_) j[f.name] = f.write(value);
    return j;
  }

  // The JSON Schema of the block, with the defaults of `defaults`.
  nlohmann::json Schema(const S& defaults = S{}) const {
    nlohmann::json properties = nlohmann::json::object();
    nlohmann::json required = nlohmann::json::array();
    for (const Field& f : fields_) {
      nlohmann::json p = f.schema;
      p["description"] = Describe(f);
      if (!f.required) p["default"] = f.write(defaults);
      properties[f.name] = std::move(p);
      if (f.required) required.push_back(f.name);
    }
    nlohmann::json schema = {{"type", "object"}, {"additionalProperties", false}, {"properties", properties}};
    if (!description_.empty()) schema["description"] = description_;
    if (!required.empty()) schema["required"] = required;
    return schema;
  }

  // One row per field (nested blocks expanded below their row), with the defaults of `defaults`; names
  // below `prefix`.
  std::vector<FieldDoc> Docs(const S& defaults = S{}, const std::string& prefix = "") const {
    std::vector<FieldDoc> rows;
    for (const Field& f : fields_) {
      rows.push_back({FieldPath(prefix, f.name), f.type, f.unit, f.range,
                      f.required ? nlohmann::json(nullptr) : f.write(defaults), f.doc, f.required});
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

  // The shared checks, for custom fields: a finite number in [min, max], an integer in [min, max].
  static std::optional<double> ReadNumber(const nlohmann::json& v, const std::string& path, double min,
                                          double max, FieldErrors& e) {
    if (!v.is_number()) {
      e.Add(path, "must be a number");
      return std::nullopt;
    }
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < min || x > max) {
      e.Add(path, "must be in [" + ShortestNumber(min) + ", " + ShortestNumber(max) + "], got " + v.dump());
      return std::nullopt;
    }
    return x;
  }
  static std::optional<int64_t> ReadInteger(const nlohmann::json& v, const std::string& path, int64_t min,
                                            int64_t max, FieldErrors& e) {
    if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(INT64_MAX))) {
      e.Add(path, "must be an integer");
      return std::nullopt;
    }
    const int64_t x = v.get<int64_t>();
    if (x < min || x > max) {
      e.Add(path, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + v.dump());
      return std::nullopt;
    }
    return x;
  }

 private:
  struct Field {
    std::string name, type, unit, range, doc;
    bool required = false;
    nlohmann::json schema;
    ReadFn read;
    WriteFn write;
    std::function<std::vector<FieldDoc>(const std::string&)> nested;
  };

  static Field Base(const char* name, const char* type, const char* unit, const char* doc) {
    Field f;
    f.name = name;
    f.type = type;
    f.unit = unit;
    f.doc = doc;
    return f;
  }
  Fields& Add(Field f) {
    fields_.push_back(std::move(f));
    return *this;
  }
  static std::string Describe(const Field& f) { return f.unit.empty() ? f.doc : f.doc + " [" + f.unit + "]"; }
  static std::string Join(const std::vector<std::string>& items) {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
    return out;
  }
  static std::string Quoted(const std::vector<std::string>& items) {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "\"" : ", \"") + item + "\"";
    return out;
  }

  std::string description_;
  std::vector<Field> fields_;
};

// A markdown reference table of `rows` (| field | type | unit | range | default | description |), the
// same one docs/ and the CLI's --help show.
inline std::string MarkdownTable(const std::vector<FieldDoc>& rows) {
  std::string out = "| field | type | unit | range | default | description |\n|---|---|---|---|---|---|\n";
  for (const FieldDoc& r : rows) {
    const std::string def = r.required                  ? "required"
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
    line += r.required ? " (required)" : " (default " + r.default_value.dump() + ")";
    out += line + "\n" + std::string(width + 4, ' ') + r.doc + "\n";
  }
  return out;
}

}  // namespace base
