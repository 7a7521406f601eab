// run_model_import (server/src/meshes/model_import_process.cpp) against the real importer,
// halfway-import-worker, and against stand-ins that misbehave on purpose: one that sleeps, one
// that never reads its stdin, one that echoes it. Each bound must stop the child and say which
// bound it was, and this process must survive every one of them.

#include <halfway/server/meshes/model_import_process.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>

namespace {

namespace server = halfway::server;
using kind = server::model_import_outcome::kind;

server::model_import_bounds worker_bounds() {
    server::model_import_bounds bounds;
    bounds.program = HALFWAY_IMPORT_WORKER;
    bounds.timeout = std::chrono::seconds(60); // a loaded CI machine: only the tests of the
                                               // timeout are about time
    return bounds;
}

// A shell script as a stand-in importer, in a folder of this test's own.
std::string stand_in(const std::string& name, const std::string& body) {
    const auto folder = std::filesystem::temp_directory_path() /
                        ("halfway-import-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(folder);
    const auto path = folder / name;
    std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
    ::chmod(path.c_str(), 0755);
    return path.string();
}

// An n x n grid of quads as an OBJ: about 15 n^2 bytes.
std::string grid_obj(int n) {
    std::string text;
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            text += "v " + std::to_string(i) + " " + std::to_string(j) + " 0\n";
        }
    }
    for (int i = 0; i + 1 < n; ++i) {
        for (int j = 0; j + 1 < n; ++j) {
            const int a = i * n + j + 1;
            text += "f " + std::to_string(a) + " " + std::to_string(a + 1) + " " +
                    std::to_string(a + n + 1) + " " + std::to_string(a + n) + "\n";
        }
    }
    return text;
}

constexpr std::string_view two_placed_triangles = R"(v 0 0 0
v 1 0 0
v 0 1 0
vn 0 0 1
vn 0 0 1
vn 0 0 1
f 1//1 2//2 3//3
)";

TEST(ModelImportProcess, AGoodObjBecomesOneExplicitMeshWithItsNormals) {
    const auto outcome = server::run_model_import(worker_bounds(), "obj", two_placed_triangles);
    ASSERT_EQ(outcome.result, kind::imported) << outcome.message;
    const auto mesh = nlohmann::json::parse(outcome.mesh_json);
    EXPECT_EQ(mesh.at("positions"), nlohmann::json::parse("[0,0,0,1,0,0,0,1,0]"));
    EXPECT_EQ(mesh.at("triangles"), nlohmann::json::parse("[0,1,2]"));
    EXPECT_EQ(mesh.at("normals"), nlohmann::json::parse("[0,0,1,0,0,1,0,0,1]"));
    EXPECT_FALSE(mesh.contains("material"));
}

TEST(ModelImportProcess, AGltfNodeTransformIsAppliedToThePositionsAndTheObjectsMerged) {
    // Two nodes draw one triangle: one in place, one moved by +10 in x and mirrored in z
    // (which must reverse its winding so that it still faces out).
    const std::string gltf = R"({
      "asset": {"version": "2.0"},
      "scene": 0,
      "scenes": [{"nodes": [0, 1]}],
      "nodes": [{"mesh": 0}, {"mesh": 0, "matrix": [1,0,0,0, 0,1,0,0, 0,0,-1,0, 10,0,0,1]}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
      "buffers": [{"byteLength": 42, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIA"}],
      "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                      {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
      "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
         "min": [0,0,0], "max": [1,1,0]},
        {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]
    })";
    const auto outcome = server::run_model_import(worker_bounds(), "gltf", gltf);
    ASSERT_EQ(outcome.result, kind::imported) << outcome.message;
    const auto mesh = nlohmann::json::parse(outcome.mesh_json);
    const auto& positions = mesh.at("positions");
    ASSERT_EQ(positions.size(), 18u) << mesh;
    double highest_x = 0;
    for (std::size_t i = 0; i < positions.size(); i += 3) {
        highest_x = std::max(highest_x, positions[i].get<double>());
    }
    EXPECT_EQ(highest_x, 11) << mesh;
    const auto& triangles = mesh.at("triangles");
    ASSERT_EQ(triangles.size(), 6u) << mesh;
    // The second copy's corners are 3..5, in the reverse order of the first's.
    EXPECT_EQ(triangles[3].get<int>() - 3, triangles[2].get<int>()) << mesh;
    EXPECT_EQ(triangles[5].get<int>() - 3, triangles[0].get<int>()) << mesh;
}

TEST(ModelImportProcess, AFileTheImporterCannotReadIsRefusedWithItsReason) {
    const auto outcome =
        server::run_model_import(worker_bounds(), "stl", "these bytes are no STL at all");
    EXPECT_EQ(outcome.result, kind::refused);
    EXPECT_FALSE(outcome.message.empty());
    EXPECT_EQ(outcome.message.find("$$$"), std::string::npos) << outcome.message;

    const auto points =
        server::run_model_import(worker_bounds(), "obj", "v 0 0 0\nv 1 0 0\nl 1 2\n");
    EXPECT_EQ(points.result, kind::refused);
    EXPECT_NE(points.message.find("no faces"), std::string::npos) << points.message;
}

TEST(ModelImportProcess, AModelPastTheMemoryBoundStopsTheImporterOnly) {
    if (!server::address_space_bound_applies()) {
        GTEST_SKIP() << "RLIMIT_AS is not applied under AddressSanitizer";
    }
    auto bounds = worker_bounds();
    bounds.memory_mib = 64; // the importer alone needs about 40 MiB of address space
    const auto outcome = server::run_model_import(bounds, "obj", grid_obj(300));
    EXPECT_EQ(outcome.result, kind::bounded) << outcome.message;
    EXPECT_NE(outcome.message.find("--import-memory-mib=64"), std::string::npos) << outcome.message;
    // The same model with room to spare imports.
    bounds.memory_mib = 2048;
    EXPECT_EQ(server::run_model_import(bounds, "obj", grid_obj(300)).result, kind::imported);
}

TEST(ModelImportProcess, AnImporterPastTheTimeoutIsKilled) {
    auto bounds = worker_bounds();
    bounds.program = stand_in("sleeps", "sleep 30");
    bounds.timeout = std::chrono::milliseconds(300);
    const auto started = std::chrono::steady_clock::now();
    const auto outcome = server::run_model_import(bounds, "obj", two_placed_triangles);
    const auto took = std::chrono::steady_clock::now() - started;
    EXPECT_EQ(outcome.result, kind::bounded);
    EXPECT_NE(outcome.message.find("--import-timeout-ms=300"), std::string::npos)
        << outcome.message;
    EXPECT_LT(took, std::chrono::seconds(10));
}

TEST(ModelImportProcess, AnImporterThatClosesItsOutputsAndRunsOnIsKilledAtTheTimeout) {
    auto bounds = worker_bounds();
    bounds.program = stand_in("detaches", "exec >&- 2>&-\nsleep 30");
    bounds.timeout = std::chrono::milliseconds(300);
    const auto outcome = server::run_model_import(bounds, "obj", two_placed_triangles);
    EXPECT_EQ(outcome.result, kind::bounded);
    EXPECT_NE(outcome.message.find("--import-timeout-ms=300"), std::string::npos)
        << outcome.message;
}

TEST(ModelImportProcess, OutputPastTheCapStopsTheImporter) {
    auto bounds = worker_bounds();
    bounds.max_output_bytes = 100;
    const auto outcome = server::run_model_import(bounds, "obj", grid_obj(20));
    EXPECT_EQ(outcome.result, kind::bounded);
    EXPECT_NE(outcome.message.find("--import-max-output-bytes=100"), std::string::npos)
        << outcome.message;
    EXPECT_TRUE(outcome.mesh_json.empty());
}

TEST(ModelImportProcess, StdinAndStdoutAreServedTogether) {
    // cat answers as it reads: writing the whole model before reading would fill both pipes
    // and wait forever (here: until the timeout).
    auto bounds = worker_bounds();
    bounds.program = stand_in("echoes", "exec cat");
    const std::string model(8u << 20, 'x');
    const auto outcome = server::run_model_import(bounds, "obj", model);
    ASSERT_EQ(outcome.result, kind::imported) << outcome.message;
    EXPECT_EQ(outcome.mesh_json.size(), model.size());
}

TEST(ModelImportProcess, AnImporterThatStopsReadingDoesNotSignalTheDaemon) {
    // Without MSG_NOSIGNAL this process would die of SIGPIPE writing the rest of the model.
    auto bounds = worker_bounds();
    bounds.program = stand_in("refuses-early", "echo 'not this one' >&2\nexit 1");
    const auto outcome = server::run_model_import(bounds, "obj", std::string(8u << 20, 'x'));
    EXPECT_EQ(outcome.result, kind::refused);
    EXPECT_EQ(outcome.message, "not this one");
}

TEST(ModelImportProcess, ACrashIsReportedWithItsSignal) {
    auto bounds = worker_bounds();
    bounds.program = stand_in("crashes", "kill -SEGV $$");
    const auto outcome = server::run_model_import(bounds, "obj", two_placed_triangles);
    EXPECT_EQ(outcome.result, kind::bounded);
    EXPECT_NE(outcome.message.find("signal 11"), std::string::npos) << outcome.message;
}

TEST(ModelImportProcess, AMissingProgramIsNotStarted) {
    auto bounds = worker_bounds();
    bounds.program = "/nonexistent/halfway-import-worker";
    const auto outcome = server::run_model_import(bounds, "obj", two_placed_triangles);
    EXPECT_EQ(outcome.result, kind::not_started);
    EXPECT_NE(outcome.message.find("No such file"), std::string::npos) << outcome.message;
}

TEST(ModelImportProcess, NoDescriptorOfTheDaemonReachesTheImporter) {
    // A descriptor without close-on-exec, as a library might leave one.
    const int leaked = ::fcntl(STDOUT_FILENO, F_DUPFD, 100);
    ASSERT_GE(leaked, 0);
    auto bounds = worker_bounds();
    bounds.program = stand_in("lists-fds", "ls /proc/self/fd");
    const auto outcome = server::run_model_import(bounds, "obj", "");
    ::close(leaked);
    ASSERT_EQ(outcome.result, kind::imported) << outcome.message;
    // ls's own listing: 0, 1, 2 and the descriptor ls opens to read the folder.
    EXPECT_EQ(outcome.mesh_json.find(std::to_string(leaked) + "\n"), std::string::npos)
        << outcome.mesh_json;
}

TEST(ModelImportProcess, ModelMediaTypesNameTheirFormats) {
    EXPECT_EQ(server::model_format_of_media_type("model/obj"), "obj");
    EXPECT_EQ(server::model_format_of_media_type("Model/GLTF-Binary"), "glb");
    EXPECT_EQ(server::model_format_of_media_type("model/gltf+json; charset=utf-8"), "gltf");
    EXPECT_EQ(server::model_format_of_media_type("model/stl"), "stl");
    EXPECT_EQ(server::model_format_of_media_type("application/ply"), "ply");
    EXPECT_FALSE(server::model_format_of_media_type("application/json").has_value());
    EXPECT_FALSE(server::model_format_of_media_type("model/obj-ish").has_value());
}

} // namespace
