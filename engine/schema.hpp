// Parameter declarations and JSON-schema validation.
//
// Every parameter is declared once, with type, range, unit, default and description, through the
// builders below. From those declarations follow: the JSON Schema that valijson (Debian's
// libvalijson-dev) validates a scene against, the defaults written into resolved_config.json, the
// unknown-key check (a typo is an error, never a silent default), and the generated docs
// (docs/config.md). Every error names the JSON pointer of the offending value.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace upm::schema {

using Json = nlohmann::ordered_json;

struct Number {
  std::string doc = {};
  std::string unit = {};  // "" for dimensionless
  std::optional<double> def = std::nullopt;
  std::optional<double> min = std::nullopt;  // inclusive
  std::optional<double> gt = std::nullopt;   // exclusive minimum
  std::optional<double> max = std::nullopt;  // inclusive
  std::optional<double> lt = std::nullopt;   // exclusive maximum
};
Json number(const Number& n);

struct Integer {
  std::string doc = {};
  std::optional<long long> def = std::nullopt;
  std::optional<long long> min = std::nullopt;
  std::optional<long long> max = std::nullopt;
};
Json integer(const Integer& n);

Json boolean(const std::string& doc, std::optional<bool> def);
Json string(const std::string& doc, std::optional<std::string> def = std::nullopt,
            const std::vector<std::string>& one_of = {});
// A fixed-length array of numbers (a point or a vector in D dimensions).
Json vector(int length, const Number& component);
// With min_items = 0 the list is optional and defaults to [].
Json array(const Json& items, const std::string& doc, int min_items = 0);

struct Property {
  std::string name;
  Json schema;
  bool required = false;
};
// An object that rejects unknown keys. With create_if_absent, a missing object is created so that
// its members' defaults appear in the resolved config.
Json object(const std::string& doc, const std::vector<Property>& properties,
            bool create_if_absent = false);

// The declaration of the value at JSON pointer `ptr` of a document that follows `schema` (through
// objects' properties and arrays' items); nullptr where the schema declares nothing there.
const Json* at(const Json& schema, const std::string& ptr);

// JSON pointer helpers ("a/b" -> "a~1b").
std::string escape_key(const std::string& key);

// Checks unknown keys and required keys, fills defaults, then validates types and ranges with
// valijson. Throws ConfigError naming the JSON pointer. `doc` is modified (defaults added).
void resolve(Json& doc, const Json& schema);

// Markdown reference of every parameter (one table row per leaf), for docs/config.md.
std::string markdown(const Json& schema, const std::string& title);

}  // namespace upm::schema
