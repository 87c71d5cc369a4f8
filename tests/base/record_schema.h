// A small JSON Schema check for the unit tests of response records (base::Fields::RecordSchema): whether
// a value a record's Write gave is what its schema says, so that a record's declaration and its schema
// are tested to agree without the daemon (the e2e test tests/e2e/openapi_validate.py validates live
// replies against the whole document). It knows the keywords the records' schemas use: type (one or a
// list), properties, required, additionalProperties: false, items, minItems, maxItems, minimum, maximum,
// maxLength, pattern, enum, anyOf and oneOf (at least one alternative); a $ref is taken as anything.
#pragma once

#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

namespace base::testing {

// Whether `value` has the JSON type `type` ("integer" is a number without a fraction; "number" any).
inline bool HasType(const nlohmann::json& value, const std::string& type) {
  if (type == "null") return value.is_null();
  if (type == "boolean") return value.is_boolean();
  if (type == "integer") return value.is_number_integer();
  if (type == "number") return value.is_number();
  if (type == "string") return value.is_string();
  if (type == "array") return value.is_array();
  if (type == "object") return value.is_object();
  return false;
}

// Every way `value` (at `path`) breaks `schema`, one text each ("history.best_m: not number"); empty
// when it conforms.
inline std::vector<std::string> SchemaMismatches(const nlohmann::json& schema, const nlohmann::json& value,
                                                 const std::string& path = "$") {
  std::vector<std::string> out;
  const auto fail = [&](const std::string& what) { out.push_back(path + ": " + what); };
  if (schema.contains("$ref")) return out;
  for (const char* alternatives : {"anyOf", "oneOf"}) {
    if (!schema.contains(alternatives)) continue;
    bool any = false;
    for (const nlohmann::json& option : schema[alternatives])
      any = any || SchemaMismatches(option, value).empty();
    if (!any) fail(std::string("matches no alternative of ") + alternatives);
  }
  if (schema.contains("type")) {
    const nlohmann::json types =
        schema["type"].is_array() ? schema["type"] : nlohmann::json::array({schema["type"]});
    bool any = false;
    for (const nlohmann::json& type : types) any = any || HasType(value, type.get<std::string>());
    if (!any) return {path + ": not " + schema["type"].dump() + ": " + value.dump()};
  }
  if (schema.contains("enum")) {
    bool any = false;
    for (const nlohmann::json& option : schema["enum"]) any = any || option == value;
    if (!any) fail("not one of " + schema["enum"].dump());
  }
  if (value.is_number()) {
    if (schema.contains("minimum") && value < schema["minimum"]) fail("below the minimum");
    if (schema.contains("maximum") && value > schema["maximum"]) fail("above the maximum");
  }
  if (value.is_string()) {
    const std::string& text = value.get_ref<const std::string&>();
    if (schema.contains("maxLength") && text.size() > schema["maxLength"].get<size_t>()) fail("too long");
    if (schema.contains("pattern") &&
        !std::regex_search(text, std::regex(schema["pattern"].get<std::string>())))
      fail("does not match " + schema["pattern"].get<std::string>());
  }
  if (value.is_array()) {
    if (schema.contains("minItems") && value.size() < schema["minItems"].get<size_t>()) fail("too few items");
    if (schema.contains("maxItems") && value.size() > schema["maxItems"].get<size_t>())
      fail("too many items");
    if (schema.contains("items")) {
      for (size_t i = 0; i < value.size(); ++i) {
        for (std::string& m :
             SchemaMismatches(schema["items"], value[i], path + "[" + std::to_string(i) + "]"))
          out.push_back(std::move(m));
      }
    }
  }
  if (value.is_object() && schema.contains("properties")) {
    if (schema.contains("required")) {
      for (const nlohmann::json& key : schema["required"]) {
        if (!value.contains(key.get<std::string>())) fail("lacks required " + key.get<std::string>());
      }
    }
    for (const auto& [key, member] : value.items()) {
      if (!schema["properties"].contains(key)) {
        if (schema.value("additionalProperties", true) == false) fail("has undeclared " + key);
        continue;
      }
      for (std::string& m : SchemaMismatches(schema["properties"][key], member, path + "." + key))
        out.push_back(std::move(m));
    }
  }
  return out;
}

// The keys of a JSON object, in its order.
inline std::vector<std::string> Keys(const nlohmann::json& object) {
  std::vector<std::string> keys;
  for (const auto& [key, _] : object.items()) keys.push_back(key);
  return keys;
}

}  // namespace base::testing
