#include <halfway/protocol/error_code.hpp>
#include <halfway/protocol/fault.hpp>

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace {

namespace protocol = halfway::protocol;

TEST(ErrorCodes, EveryCodeOfProtocolSectionFiveExistsWithItsStatus) {
    const std::pair<std::string_view, int> required[] = {{"invalid_json", 400},
                                                         {"unknown_field", 400},
                                                         {"missing_field", 400},
                                                         {"wrong_type", 400},
                                                         {"invalid_value", 400},
                                                         {"degenerate_camera", 400},
                                                         {"index_out_of_range", 400},
                                                         {"too_large", 413},
                                                         {"unsupported_media_type", 415},
                                                         {"not_acceptable", 406},
                                                         {"method_not_allowed", 405},
                                                         {"queue_full", 503},
                                                         {"deadline_exceeded", 504},
                                                         {"not_ready", 409},
                                                         {"not_found", 404},
                                                         {"render_failed", 500},
                                                         {"job_store_unavailable", 503},
                                                         {"unknown_mesh", 400},
                                                         {"bad_model", 422}};
    for (const auto& [name, status] : required) {
        const auto code = protocol::error_code_from_name(name);
        ASSERT_TRUE(code.has_value()) << name;
        EXPECT_EQ(protocol::describe(*code).http_status, status) << name;
        EXPECT_EQ(protocol::describe(*code).name, name);
    }
}

TEST(ErrorCodes, NamesAndTitlesAreUnique) {
    std::set<std::string_view> names;
    std::set<std::string_view> titles;
    for (const auto& info : protocol::all_error_codes()) {
        EXPECT_TRUE(names.insert(info.name).second) << info.name;
        EXPECT_TRUE(titles.insert(info.title).second) << info.title;
    }
    EXPECT_FALSE(protocol::error_code_from_name("no_such_code").has_value());
}

TEST(ProblemDocument, FollowsRfc9457WithCodeAndPointer) {
    const protocol::fault faults[] = {
        {protocol::error_code::invalid_value, "/lights/0/attenuation",
         "lights[0].attenuation: all three terms are 0"},
        {protocol::error_code::unknown_field, "/image/widht", "image.widht: unknown field"}};
    const auto doc = protocol::problem_document(faults);
    EXPECT_EQ(doc.at("type"), "/errors/invalid_value");
    EXPECT_EQ(doc.at("title"), "Invalid value");
    EXPECT_EQ(doc.at("status"), 400);
    EXPECT_EQ(doc.at("code"), "invalid_value");
    EXPECT_EQ(doc.at("pointer"), "/lights/0/attenuation");
    EXPECT_EQ(doc.at("detail"), "lights[0].attenuation: all three terms are 0");
    ASSERT_EQ(doc.at("errors").size(), 2u);
    EXPECT_EQ(doc.at("errors")[1].at("pointer"), "/image/widht");
}

TEST(ProblemDocument, OmitsThePointerWhenTheFaultHasNoPlace) {
    const protocol::fault faults[] = {{protocol::error_code::queue_full, std::nullopt, "busy"}};
    const auto doc = protocol::problem_document(faults);
    EXPECT_FALSE(doc.contains("pointer"));
    EXPECT_EQ(doc.at("status"), 503);
}

} // namespace
