#include "engine/config.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/errors.hpp"
#include "engine/scene.hpp"

namespace upm {

using schema::Json;

Json parse_config_text(const std::string& text, const std::string& source) {
  try {
    return Json::parse(text, nullptr, true, /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    // e.byte is 1-based, pointing at the offending character.
    std::size_t line = 1, col = 1;
    for (std::size_t k = 0; k + 1 < e.byte && k < text.size(); ++k) {
      if (text[k] == '\n')
        ++line, col = 1;
      else
        ++col;
    }
    std::string what = e.what();
    const auto pos = what.find("syntax error");
    if (pos != std::string::npos) what = what.substr(pos);
    throw ConfigError(source + ":" + std::to_string(line) + ":" + std::to_string(col),
                      "malformed JSON: " + what + " (configs are plain JSON: no comments, no " +
                          "trailing commas; put explanations in a \"notes\" field)");
  } catch (const Json::exception& e) {  // e.g. a number too large for a double
    std::string what = e.what();
    const auto pos = what.find("] ");
    if (pos != std::string::npos) what = what.substr(pos + 2);
    throw ConfigError(source, "malformed JSON: " + what);
  }
}

Json load_config_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path,
                      "is a directory, not a config file (give a scene's .json file, e.g. "
                      "configs/scott_russell_d0210.json)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, "cannot read the config file (no such file or no permission)");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path, "error while reading the config file");
  return parse_config_text(ss.str(), path);
}

void apply_override(Json& doc, const std::string& assignment, const Registry* registry) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || assignment.empty() || assignment[0] != '/')
    throw UsageError("--set " + assignment + ": expected /json/pointer=VALUE, e.g. " +
                     "--set /time/end=0.5");
  const std::string ptr = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  Json value = Json::parse(text, nullptr, false);
  if (value.is_discarded()) {
    const Json* key = nullptr;
    Json scene;
    if (registry) {
      scene = scene_schema(config_dimension(doc), *registry);
      key = schema::at(scene, ptr);
    }
    if (!key || key->value("type", "") != "string")
      throw UsageError("--set " + assignment + ": VALUE is not valid JSON (quote a string: " + ptr +
                       "='\"text\"')");
    value = text;
  }
  try {
    doc[Json::json_pointer(ptr)] = value;
  } catch (const Json::exception& e) {
    throw ConfigError(ptr, std::string("--set cannot assign here: ") + e.what());
  }
}

int config_dimension(const Json& doc) {
  if (doc.is_object() && doc.contains("dimension") && doc["dimension"].is_number_integer()) {
    const int d = doc["dimension"].get<int>();
    if (d == 2 || d == 3) return d;
  }
  return 2;
}

namespace {

// /modules/sph/wcsph/kernel is /kernel's older name: moved there (the object rebuilt without it).
// No reference into `doc` is held across an insertion: ordered_json's storage is a vector.
void move_kernel_key(Json& doc) {
  static const Json::json_pointer old_ptr("/modules/sph/wcsph");
  if (!doc.is_object() || !doc.contains(old_ptr) || !doc[old_ptr].is_object() ||
      !doc[old_ptr].contains("kernel"))
    return;
  const Json kernel = doc[old_ptr]["kernel"];
  if (doc.contains("kernel") && doc["kernel"] != kernel)
    throw ConfigError("/modules/sph/wcsph/kernel",
                      "is /kernel's older name and disagrees with /kernel (" +
                          doc["kernel"].dump() + "): give the kernel once, as /kernel");
  Json rest = Json::object();
  for (const auto& [k, v] : doc[old_ptr].items())
    if (k != "kernel") rest[k] = v;
  doc[old_ptr] = std::move(rest);
  doc["kernel"] = kernel;
}

}  // namespace

Json resolve_config(Json doc, const Registry& registry) {
  move_kernel_key(doc);
  schema::resolve(doc, scene_schema(config_dimension(doc), registry));
  // A derived default, written out so the resolved config shows the value used.
  if (!doc["output"].contains("checkpoint_interval"))
    doc["output"]["checkpoint_interval"] = 10.0 * doc["output"]["interval"].get<double>();
  return doc;
}

}  // namespace upm
