#include "engine/schema.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include "engine/errors.hpp"

namespace upm::schema {

namespace {

void put_doc(Json& s, const std::string& doc) {
  if (!doc.empty()) s["description"] = doc;
}

template <class T>
void put(Json& s, const char* key, const std::optional<T>& v) {
  if (v) s[key] = *v;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j)
    row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

bool is_object_schema(const Json& s) {
  return s.contains("properties");
}

// Unknown keys and required keys, recursively. Values of the wrong type are left to valijson.
void check_keys(const Json& doc, const Json& s, const std::string& ptr) {
  if (is_object_schema(s) && doc.is_object()) {
    const Json& props = s["properties"];
    for (const auto& [key, value] : doc.items()) {
      if (!props.contains(key)) {
        std::string best;
        std::size_t best_d = 3;  // suggest only close matches
        std::string allowed;
        for (const auto& [name, _] : props.items()) {
          allowed += (allowed.empty() ? "" : ", ") + name;
          const std::size_t d = edit_distance(key, name);
          if (d < best_d) best_d = d, best = name;
        }
        std::string msg = "unknown key '" + key + "'";
        if (!best.empty()) msg += " (did you mean '" + best + "'?)";
        msg += allowed.empty() ? "; nothing is allowed here" : "; allowed here: " + allowed;
        throw ConfigError(ptr + "/" + escape_key(key), msg);
      }
      check_keys(value, props[key], ptr + "/" + escape_key(key));
    }
    if (s.contains("required")) {
      for (const auto& req : s["required"]) {
        const std::string key = req.get<std::string>();
        if (!doc.contains(key)) {
          const Json& p = props[key];
          std::string msg = "required key is missing";
          if (p.contains("description")) msg += ": " + p["description"].get<std::string>();
          throw ConfigError(ptr + "/" + escape_key(key), msg);
        }
      }
    }
  } else if (s.contains("items") && doc.is_array()) {
    for (std::size_t i = 0; i < doc.size(); ++i)
      check_keys(doc[i], s["items"], ptr + "/" + std::to_string(i));
  }
}

void fill_defaults(Json& doc, const Json& s) {
  if (is_object_schema(s) && doc.is_object()) {
    for (const auto& [key, p] : s["properties"].items()) {
      if (!doc.contains(key)) {
        if (p.contains("default"))
          doc[key] = p["default"];
        else if (p.value("x-create", false))
          doc[key] = Json::object();
        else
          continue;
      }
      fill_defaults(doc[key], p);
    }
  } else if (s.contains("items") && doc.is_array()) {
    for (auto& item : doc)
      fill_defaults(item, s["items"]);
  }
}

std::string format_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// "a number > 0 (m)", "an integer in [1, 3]", ...
std::string describe(const Json& s) {
  std::string type = s.value("type", "");
  std::string out;
  if (s.contains("enum")) {
    out = "one of";
    for (const auto& e : s["enum"])
      out += " " + e.dump();
    return out;
  }
  if (type == "number" || type == "integer") {
    out = type == "number" ? "a number" : "an integer";
    std::vector<std::string> bounds;
    if (s.contains("minimum")) bounds.push_back(">= " + format_number(s["minimum"].get<double>()));
    if (s.contains("exclusiveMinimum"))
      bounds.push_back("> " + format_number(s["exclusiveMinimum"].get<double>()));
    if (s.contains("maximum")) bounds.push_back("<= " + format_number(s["maximum"].get<double>()));
    if (s.contains("exclusiveMaximum"))
      bounds.push_back("< " + format_number(s["exclusiveMaximum"].get<double>()));
    for (std::size_t i = 0; i < bounds.size(); ++i)
      out += (i ? " and " : " ") + bounds[i];
    if (s.contains("x-unit") && !s["x-unit"].get<std::string>().empty())
      out += " [" + s["x-unit"].get<std::string>() + "]";
    return out;
  }
  if (type == "array") {
    if (s.contains("minItems") && s.contains("maxItems") && s["minItems"] == s["maxItems"])
      return "an array of " + s["minItems"].dump() + " " +
             (s["items"].value("type", "") == "number" ? "numbers" : "values");
    if (s.contains("minItems")) return "an array of at least " + s["minItems"].dump() + " items";
    return "an array";
  }
  if (type == "object") return "an object";
  if (type == "boolean") return "true or false";
  if (type == "string") return "a string";
  return type;
}

// Walks valijson's context ("<root>", "[time]", "[0]", ...) through the document to a pointer and
// the subschema that failed.
struct Located {
  std::string pointer;
  const Json* schema;
  const Json* value;
};

Located locate(const std::vector<std::string>& context, const Json& doc, const Json& s) {
  Located loc{"", &s, &doc};
  for (std::size_t i = 1; i < context.size(); ++i) {
    const std::string& c = context[i];
    if (c.size() < 2 || c.front() != '[' || c.back() != ']') break;
    const std::string key = c.substr(1, c.size() - 2);
    if (loc.value->is_array()) {
      const std::size_t idx = std::stoul(key);
      if (idx >= loc.value->size()) break;
      loc.value = &(*loc.value)[idx];
      if (loc.schema->contains("items")) loc.schema = &(*loc.schema)["items"];
      loc.pointer += "/" + key;
    } else if (loc.value->is_object() && loc.value->contains(key)) {
      loc.value = &(*loc.value)[key];
      if (loc.schema->contains("properties") && (*loc.schema)["properties"].contains(key))
        loc.schema = &(*loc.schema)["properties"][key];
      loc.pointer += "/" + escape_key(key);
    } else {
      break;
    }
  }
  return loc;
}

}  // namespace

Json number(const Number& n) {
  Json s = {{"type", "number"}};
  put_doc(s, n.doc);
  s["x-unit"] = n.unit;
  put(s, "default", n.def);
  put(s, "minimum", n.min);
  put(s, "maximum", n.max);
  put(s, "exclusiveMinimum", n.gt);
  put(s, "exclusiveMaximum", n.lt);
  return s;
}

Json integer(const Integer& n) {
  Json s = {{"type", "integer"}};
  put_doc(s, n.doc);
  put(s, "default", n.def);
  put(s, "minimum", n.min);
  put(s, "maximum", n.max);
  return s;
}

Json boolean(const std::string& doc, std::optional<bool> def) {
  Json s = {{"type", "boolean"}};
  put_doc(s, doc);
  put(s, "default", def);
  return s;
}

Json string(const std::string& doc, std::optional<std::string> def,
            const std::vector<std::string>& one_of) {
  Json s = {{"type", "string"}};
  put_doc(s, doc);
  put(s, "default", def);
  if (!one_of.empty()) s["enum"] = one_of;
  return s;
}

Json vector(int length, const Number& component) {
  Number c = component;
  Json s = {{"type", "array"}, {"minItems", length}, {"maxItems", length}};
  put_doc(s, c.doc);
  if (c.def) s["default"] = Json::array();
  if (c.def)
    for (int i = 0; i < length; ++i)
      s["default"].push_back(*c.def);
  c.doc.clear();
  c.def.reset();
  s["items"] = number(c);
  s["x-unit"] = c.unit;
  return s;
}

Json array(const Json& items, const std::string& doc, int min_items) {
  Json s = {{"type", "array"}, {"items", items}};
  put_doc(s, doc);
  if (min_items > 0)
    s["minItems"] = min_items;
  else
    s["default"] = Json::array();  // an optional list defaults to empty
  return s;
}

Json object(const std::string& doc, const std::vector<Property>& properties,
            bool create_if_absent) {
  Json s = {{"type", "object"}, {"additionalProperties", false}};
  put_doc(s, doc);
  s["properties"] = Json::object();
  Json required = Json::array();
  for (const auto& p : properties) {
    s["properties"][p.name] = p.schema;
    if (p.required) required.push_back(p.name);
  }
  if (!required.empty()) s["required"] = required;
  if (create_if_absent) s["x-create"] = true;
  return s;
}

const Json* at(const Json& schema, const std::string& ptr) {
  const Json* s = &schema;
  Json::json_pointer p;
  try {
    p = Json::json_pointer(ptr);
  } catch (const Json::exception&) {
    return nullptr;
  }
  std::vector<std::string> tokens;
  for (Json::json_pointer q = p; !q.empty(); q.pop_back())
    tokens.insert(tokens.begin(), q.back());
  for (const auto& token : tokens) {
    if (s->contains("properties") && (*s)["properties"].contains(token))
      s = &(*s)["properties"][token];
    else if (s->contains("items") && !token.empty() &&
             std::all_of(token.begin(), token.end(),
                         [](unsigned char c) { return std::isdigit(c); }))
      s = &(*s)["items"];
    else
      return nullptr;
  }
  return s;
}

std::string escape_key(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

void resolve(Json& doc, const Json& s) {
  if (!doc.is_object()) throw ConfigError("", "the scene must be a JSON object");
  check_keys(doc, s, "");
  fill_defaults(doc, s);
  check_keys(doc, s, "");  // required keys after defaults

  // valijson works on nlohmann::json (unordered); the order of keys does not matter to it.
  const nlohmann::json plain_schema = nlohmann::json::parse(s.dump());
  const nlohmann::json plain_doc = nlohmann::json::parse(doc.dump());
  valijson::Schema vschema;
  valijson::SchemaParser parser;
  valijson::adapters::NlohmannJsonAdapter schema_adapter(plain_schema);
  parser.populateSchema(schema_adapter, vschema);
  valijson::Validator validator(valijson::Validator::kStrongTypes);
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter doc_adapter(plain_doc);
  if (validator.validate(vschema, doc_adapter, &results)) return;

  // valijson records the innermost failure first, then one line per enclosing value.
  valijson::ValidationResults::Error error;
  results.popError(error);
  const Located loc = locate(error.context, doc, s);
  std::string msg = "expected " + describe(*loc.schema) + ", got " + loc.value->dump();
  if (loc.schema->contains("description"))
    msg += " (" + (*loc.schema)["description"].get<std::string>() + ")";
  throw ConfigError(loc.pointer.empty() ? "/" : loc.pointer, msg);
}

namespace {

void markdown_rows(const Json& s, const std::string& ptr, std::ostringstream& os) {
  if (is_object_schema(s)) {
    std::vector<std::string> required;
    if (s.contains("required"))
      for (const auto& r : s["required"])
        required.push_back(r.get<std::string>());
    for (const auto& [key, p] : s["properties"].items()) {
      const std::string child = ptr + "/" + escape_key(key);
      const bool req = std::find(required.begin(), required.end(), key) != required.end();
      if (is_object_schema(p)) {
        os << "| `" << child << "` | object | " << (req ? "required" : "optional") << " | | "
           << p.value("description", "") << " |\n";
        markdown_rows(p, child, os);
      } else if (p.contains("items") && is_object_schema(p["items"])) {
        os << "| `" << child << "` | array of objects | " << (req ? "required" : "[]") << " | | "
           << p.value("description", "") << " |\n";
        markdown_rows(p["items"], child + "/N", os);
      } else {
        std::string def = req ? "required" : (p.contains("default") ? p["default"].dump() : "");
        std::string range = describe(p);
        os << "| `" << child << "` | " << range << " | " << def << " | " << p.value("x-unit", "")
           << " | " << p.value("description", "") << " |\n";
      }
    }
  }
}

}  // namespace

std::string markdown(const Json& s, const std::string& title) {
  std::ostringstream os;
  os << "## " << title << "\n\n";
  os << "| pointer | type and range | default | unit | description |\n";
  os << "|---|---|---|---|---|\n";
  markdown_rows(s, "", os);
  return os.str();
}

}  // namespace upm::schema
