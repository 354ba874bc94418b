// Strict reading of occplan's own JSON files (partial evaluations and comparisons): every
// missing key or wrong type is one std::invalid_argument naming the file and the key's path.
// Header-only; the modules that read JSON link nlohmann_json themselves.
#pragma once

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>

namespace occplan::json_fields {

/// Throws std::invalid_argument("<source>: <what>").
[[noreturn]] inline void Bad(const std::string& source, const std::string& what) {
  throw std::invalid_argument(source + ": " + what);
}

/// j[key], or Bad naming `path`.`key` when j is not an object holding it.
template <typename Json>
const Json& Field(const Json& j, const char* key, const std::string& source,
                  const std::string& path) {
  if (!j.is_object() || !j.contains(key)) Bad(source, path + "." + key + " is missing");
  return j.at(key);
}

/// j[key] as T, or Bad naming `path`.`key` when it is missing or of another type.
template <typename T, typename Json>
T Get(const Json& j, const char* key, const std::string& source, const std::string& path) {
  const Json& v = Field(j, key, source, path);
  try {
    return v.template get<T>();
  } catch (const std::exception&) {
    Bad(source, path + "." + key + " has the wrong type");
  }
}

}  // namespace occplan::json_fields
