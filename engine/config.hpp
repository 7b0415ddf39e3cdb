// Loading a scene: read the JSON file (file:line:column for malformed JSON), apply --set
// overrides in order, then resolve against the schema (unknown keys, defaults, types, ranges).
#pragma once

#include <string>
#include <vector>

#include "engine/module.hpp"
#include "engine/schema.hpp"

namespace upm {

schema::Json load_config_file(const std::string& path);
schema::Json parse_config_text(const std::string& text, const std::string& source);

// Applies one "/json/pointer=VALUE" assignment; VALUE is parsed as JSON. Creates missing
// intermediate objects, so a key the file leaves to its default can be set. A VALUE that is not
// valid JSON is taken as a plain string where the scene's schema (from `registry`) declares the key
// a string (--set /modules/sph/wcsph/density_diffusion=molteni); elsewhere it is a UsageError.
void apply_override(schema::Json& doc, const std::string& assignment,
                    const Registry* registry = nullptr);

// Returns the resolved config (defaults filled in, same shape as the input). Throws ConfigError.
schema::Json resolve_config(schema::Json doc, const Registry& registry);

// The dimension a (resolved or raw) config asks for; 2 if absent or invalid.
int config_dimension(const schema::Json& doc);

}  // namespace upm
