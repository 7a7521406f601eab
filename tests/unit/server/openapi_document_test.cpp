// The OpenAPI document /v1/openapi.json serves: it resolves offline (every $ref inside it), its
// scene schema is protocol/scene.schema.json (the one schema, bundled, not copied), every
// operation has a unique operationId and declared tags, every scene example is a scene the
// parser accepts, and every problem example is what the error code table says.

#include "ops/embedded.hpp"

#include <halfway/protocol/error_code.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/server/ops/openapi_document.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cctype>
#include <set>
#include <string>

namespace halfway::server {
namespace {

using json = nlohmann::json;

json bundled() {
    return json::parse(bundled_openapi_json());
}

void collect_references(const json& node, std::vector<std::string>& found) {
    if (node.is_object()) {
        for (const auto& [key, value] : node.items()) {
            if (key == "$ref" && value.is_string()) {
                found.push_back(value.get<std::string>());
            } else {
                collect_references(value, found);
            }
        }
    } else if (node.is_array()) {
        for (const auto& item : node) {
            collect_references(item, found);
        }
    }
}

TEST(OpenApiDocument, EveryReferenceResolvesInsideTheDocument) {
    const auto document = bundled();
    std::vector<std::string> references;
    collect_references(document, references);
    ASSERT_GT(references.size(), 20u);
    for (const auto& reference : references) {
        ASSERT_TRUE(reference.starts_with("#/")) << reference << " leaves the document";
        EXPECT_TRUE(document.contains(json::json_pointer(reference.substr(1))))
            << reference << " names nothing";
    }
}

// Whether `bundled` is `original` as the bundler writes it: references rebased, and a boolean
// subschema as its object equivalent ({} for true, {"not": {}} for false). Values (defaults,
// constants, enums, examples) must be equal as they are. The first difference goes to `where`.
bool same_schema(const json& original, const json& bundled, const std::string& path,
                 bool value_position, std::string& where) {
    if (original.is_boolean() && !value_position) {
        const json expected = original.get<bool>() ? json::object() : json{{"not", json::object()}};
        if (bundled == expected) {
            return true;
        }
    }
    if (original.is_object() && bundled.is_object() && !value_position) {
        if (original.size() != bundled.size()) {
            where = path + " (members)";
            return false;
        }
        for (const auto& [key, value] : original.items()) {
            if (!bundled.contains(key)) {
                where = path + "/" + key + " (missing)";
                return false;
            }
            if (key == "$ref" && value.is_string()) {
                const auto target = value.get<std::string>();
                const std::string rebased =
                    target.starts_with("#/$defs/")
                        ? "#/components/schemas/scene/$defs/" + target.substr(8)
                        : target;
                if (bundled.at(key) != rebased) {
                    where = path + "/$ref";
                    return false;
                }
                continue;
            }
            const bool value_member =
                key == "default" || key == "const" || key == "enum" || key == "examples";
            if (!same_schema(value, bundled.at(key), path + "/" + key, value_member, where)) {
                return false;
            }
        }
        return true;
    }
    if (original.is_array() && bundled.is_array() && !value_position) {
        if (original.size() != bundled.size()) {
            where = path + " (length)";
            return false;
        }
        for (std::size_t i = 0; i < original.size(); ++i) {
            if (!same_schema(original[i], bundled[i], path + "/" + std::to_string(i), false,
                             where)) {
                return false;
            }
        }
        return true;
    }
    if (original != bundled) {
        where = path;
        return false;
    }
    return true;
}

TEST(OpenApiDocument, SceneSchemaIsTheProtocolSchema) {
    const auto document = bundled();
    const auto& scene = document.at("/components/schemas/scene"_json_pointer);
    auto original = json::parse(protocol::scene_schema_json());
    EXPECT_FALSE(scene.contains("$id")) << "an $id would rebase the references";
    EXPECT_FALSE(scene.contains("$schema"));
    original.erase("$id");
    original.erase("$schema");
    std::string where;
    EXPECT_TRUE(same_schema(original, scene, "", false, where)) << "differs at " << where;
    // And the comparison can fail: a changed default is not the schema.
    auto changed = scene;
    changed["/properties/shading/default"_json_pointer] = "fragment";
    EXPECT_FALSE(same_schema(original, changed, "", false, where));
    // A boolean subschema was written as an object (the camera's then / else forbid fields).
    EXPECT_EQ(scene.at("/$defs/camera/then/properties/fovy"_json_pointer),
              (json{{"not", json::object()}}));
}

TEST(OpenApiDocument, EveryOperationHasAUniqueIdAndDeclaredTags) {
    const auto document = bundled();
    std::set<std::string> declared;
    for (const auto& tag : document.at("tags")) {
        EXPECT_FALSE(tag.value("description", "").empty()) << tag.dump();
        declared.insert(tag.at("name").get<std::string>());
    }
    std::set<std::string> ids;
    std::set<std::string> used;
    for (const auto& [path, operations] : document.at("paths").items()) {
        for (const auto& [method, operation] : operations.items()) {
            const auto id = operation.value("operationId", "");
            EXPECT_FALSE(id.empty()) << method << " " << path;
            EXPECT_TRUE(ids.insert(id).second) << id << " is used twice";
            ASSERT_TRUE(operation.contains("tags")) << method << " " << path;
            for (const auto& tag : operation.at("tags")) {
                EXPECT_TRUE(declared.contains(tag.get<std::string>())) << tag << " undeclared";
                used.insert(tag.get<std::string>());
            }
        }
    }
    EXPECT_EQ(used, declared) << "a declared tag no operation carries";
}

TEST(OpenApiDocument, SceneExamplesAreScenesTheParserAccepts) {
    const auto document = bundled();
    int checked = 0;
    for (const auto& [path, operations] : document.at("paths").items()) {
        for (const auto& [method, operation] : operations.items()) {
            if (!operation.contains("requestBody")) {
                continue;
            }
            const auto& body = operation.at("/requestBody/content/application~1json"_json_pointer);
            const auto& examples = body.at("examples");
            const bool is_scene =
                body.at("schema").value("$ref", std::string()) == "#/components/schemas/scene";
            // The one JSON body that is not a scene: POST /v1/meshes's explicit mesh.
            EXPECT_TRUE(is_scene || path == "/v1/meshes") << path;
            EXPECT_EQ(examples.contains("default_scene"), is_scene) << path;
            for (const auto& [name, example] : examples.items()) {
                const auto text = example.at("value").dump();
                const auto faults = is_scene ? protocol::parse_scene(text).faults
                                             : protocol::parse_mesh(text, {}).faults;
                EXPECT_TRUE(faults.empty()) << path << " example " << name << ": "
                                            << (faults.empty() ? "" : faults[0].detail);
                ++checked;
            }
        }
    }
    EXPECT_GE(checked, 6) << "three examples on each of the two scene bodies";
}

void check_problem_examples(const json& responses, int& checked) {
    for (const auto& [status, answer] : responses.items()) {
        if (!answer.contains("content") ||
            !answer.at("content").contains("application/problem+json")) {
            continue;
        }
        const auto& media = answer.at("content").at("application/problem+json");
        if (!media.contains("examples")) {
            continue;
        }
        for (const auto& [name, example] : media.at("examples").items()) {
            const auto& problem = example.at("value");
            const auto code = protocol::error_code_from_name(problem.at("code").get<std::string>());
            ASSERT_TRUE(code) << problem.dump();
            const auto& info = protocol::describe(*code);
            EXPECT_EQ(problem.at("type"), "/errors/" + std::string(info.name));
            EXPECT_EQ(problem.at("title"), info.title);
            // A component response is named, not numbered; 431 is too_large of the headers, the
            // one status the transport overrides.
            const bool numbered = std::isdigit(static_cast<unsigned char>(status.front())) != 0;
            if (numbered) {
                EXPECT_EQ(problem.at("status"), std::stoi(status)) << "not its response's status";
            }
            if (!numbered || std::stoi(status) != 431) {
                EXPECT_EQ(problem.at("status"), info.http_status) << problem.dump();
            }
            ++checked;
        }
    }
}

TEST(OpenApiDocument, ProblemExamplesFollowTheErrorCodeTable) {
    const auto document = bundled();
    int checked = 0;
    for (const auto& [path, operations] : document.at("paths").items()) {
        for (const auto& [method, operation] : operations.items()) {
            check_problem_examples(operation.at("responses"), checked);
        }
    }
    check_problem_examples(document.at("/components/responses"_json_pointer), checked);
    EXPECT_GT(checked, 30);
}

} // namespace
} // namespace halfway::server
