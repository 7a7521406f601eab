#include "ops/embedded.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/server/ops/openapi_document.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace halfway::server {

namespace {

using ordered = nlohmann::ordered_json;

constexpr std::string_view defs_prefix = "#/$defs/";
constexpr std::string_view bundled_defs_prefix = "#/components/schemas/scene/$defs/";

// The keywords whose value is a subschema, a map of them or a list of them (JSON Schema
// 2020-12). additionalProperties and unevaluatedProperties are left out: OpenAPI tools have
// always read `false` there.
bool holds_one_subschema(std::string_view key) {
    return key == "items" || key == "not" || key == "if" || key == "then" || key == "else" ||
           key == "contains" || key == "propertyNames";
}
bool holds_subschema_map(std::string_view key) {
    return key == "properties" || key == "patternProperties" || key == "$defs" ||
           key == "dependentSchemas";
}
bool holds_subschema_list(std::string_view key) {
    return key == "prefixItems" || key == "allOf" || key == "anyOf" || key == "oneOf";
}

void bundle_schema(ordered& node);

// A boolean schema as its object equivalent: true accepts anything ({}), false nothing
// ({"not": {}}). Both are valid JSON Schema and OpenAPI 3.1, but Redocly (and other OpenAPI
// tools) refuse a boolean where a Schema Object is expected.
void bundle_subschema(ordered& schema) {
    if (schema.is_boolean()) {
        schema = schema.get<bool>() ? ordered::object() : ordered{{"not", ordered::object()}};
    } else {
        bundle_schema(schema);
    }
}

// The schema's own references are relative to the schema document; inside the OpenAPI
// document they must name the place the schema now occupies. And its boolean subschemas
// become objects (bundle_subschema).
void bundle_schema(ordered& node) {
    if (node.is_object()) {
        for (auto& [key, value] : node.items()) {
            if (key == "$ref" && value.is_string()) {
                const auto target = value.get<std::string>();
                if (target.starts_with(defs_prefix)) {
                    value = std::string(bundled_defs_prefix) + target.substr(defs_prefix.size());
                }
            } else if (holds_one_subschema(key)) {
                bundle_subschema(value);
            } else if (holds_subschema_map(key) && value.is_object()) {
                for (auto& [name, subschema] : value.items()) {
                    bundle_subschema(subschema);
                }
            } else if (holds_subschema_list(key) && value.is_array()) {
                for (auto& subschema : value) {
                    bundle_subschema(subschema);
                }
            } else {
                bundle_schema(value);
            }
        }
    } else if (node.is_array()) {
        for (auto& item : node) {
            bundle_schema(item);
        }
    }
}

std::string bundle() {
    auto document = ordered::parse(openapi_json());
    auto schema = ordered::parse(protocol::scene_schema_json());
    // Its $id would make resolvers read the rebased references against /v1/scene.schema.json,
    // and $schema is the document's dialect already (OpenAPI 3.1 is JSON Schema 2020-12).
    schema.erase("$id");
    schema.erase("$schema");
    bundle_schema(schema);
    document["components"]["schemas"]["scene"] = std::move(schema);
    const auto default_scene = ordered::parse(protocol::default_scene_json());
    for (auto& [path, operations] : document["paths"].items()) {
        for (auto& [method, operation] : operations.items()) {
            // Only where the body is a scene (POST /v1/meshes takes a mesh).
            if (!operation.contains("requestBody") ||
                operation["requestBody"]["content"]["application/json"]["schema"].value(
                    "$ref", std::string()) != "#/components/schemas/scene") {
                continue;
            }
            operation["requestBody"]["content"]["application/json"]["examples"]["default_scene"] =
                ordered{{"summary", "The embedded default scene (GET /v1/default-scene.json)"},
                        {"value", default_scene}};
        }
    }
    return document.dump(2) + "\n";
}

} // namespace

std::string_view bundled_openapi_json() {
    static const std::string bundled = bundle();
    return bundled;
}

} // namespace halfway::server
