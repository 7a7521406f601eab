#include <halfway/protocol/error_code.hpp>
#include <halfway/server/jobs/redis_client.hpp>
#include <halfway/server/jobs/redis_job_fields.hpp>

#include <algorithm>
#include <array>
#include <charconv>

namespace halfway::server {

namespace redis_jobs {

keys::keys(std::string prefix)
    : stream(prefix + ":jobs"), group("renderers"), stream_bytes(prefix + ":jobs:bytes"),
      results(prefix + ":results"), results_bytes(prefix + ":results:bytes"),
      charges(prefix + ":results:charges"), job_prefix(prefix + ":job:"),
      mesh_prefix(prefix + ":mesh:") {}

bool is_job_id(std::string_view id) {
    return id.size() == 32 && std::all_of(id.begin(), id.end(), [](char c) {
               return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
           });
}

std::string_view status_field(job_phase phase) {
    return names_of(phase).stored;
}

std::optional<job_phase> phase_from_status_field(std::string_view text) {
    for (const auto& names : job_phase_table) {
        if (names.stored == text) {
            return names.phase;
        }
    }
    return std::nullopt;
}

namespace {

std::string number_text(double value) {
    std::array<char, 64> text{};
    const auto result = std::to_chars(text.data(), text.data() + text.size(), value);
    return std::string(text.data(), result.ptr);
}

std::optional<double> number_field(const std::optional<std::string>& text, std::string_view name) {
    if (!text) {
        return std::nullopt;
    }
    double value = 0;
    const auto [end, error] = std::from_chars(text->data(), text->data() + text->size(), value);
    if (error != std::errc{} || end != text->data() + text->size()) {
        throw redis_error("the job record's " + std::string(name) + " is not a number: '" +
                          text->substr(0, 40) + "'");
    }
    return value;
}

constexpr std::array<std::string_view, 11> record_view_fields{
    "status", "format", "etag",         "queue_ms",      "render_ms", "encode_ms",
    "error",  "detail", "tessellation", "shading_error", "image"};

} // namespace

std::vector<std::pair<std::string, std::string>> finished_fields(job_phase phase,
                                                                 const job_outcome& outcome) {
    std::vector<std::pair<std::string, std::string>> fields;
    fields.emplace_back("status", std::string(status_field(phase)));
    fields.emplace_back("queue_ms", number_text(outcome.queue_ms));
    if (phase == job_phase::done) {
        fields.emplace_back("render_ms", number_text(outcome.render_ms));
        fields.emplace_back("encode_ms", number_text(outcome.encode_ms));
        fields.emplace_back("image", std::string(outcome.bytes.begin(), outcome.bytes.end()));
    }
    if (outcome.error) {
        fields.emplace_back("error", std::string(protocol::describe(*outcome.error).name));
    }
    fields.emplace_back("detail", outcome.detail);
    if (!outcome.tessellation.empty()) {
        fields.emplace_back("tessellation", outcome.tessellation);
    }
    if (!outcome.shading_error.empty()) {
        fields.emplace_back("shading_error", outcome.shading_error);
    }
    return fields;
}

std::span<const std::string_view> view_fields(bool with_image) {
    return std::span(record_view_fields).first(record_view_fields.size() - (with_image ? 0 : 1));
}

job_store::job_view decode_view(std::string id,
                                std::span<const std::optional<std::string>> values) {
    if (values.size() < view_fields(false).size()) {
        throw redis_error("the job record came with " + std::to_string(values.size()) +
                          " fields, not " + std::to_string(view_fields(false).size()));
    }
    job_store::job_view view;
    view.id = std::move(id);
    const auto phase = values[0] ? phase_from_status_field(*values[0]) : std::nullopt;
    if (!phase) {
        throw redis_error("the job record's status is not one of this daemon's: '" +
                          values[0].value_or("(none)").substr(0, 40) + "'");
    }
    view.phase = *phase;
    const auto format = values[1] ? renderer::format_from_name(*values[1]) : std::nullopt;
    if (!format) {
        throw redis_error("the job record's format is not png, exr or tiff: '" +
                          values[1].value_or("(none)").substr(0, 40) + "'");
    }
    view.format = *format;
    view.etag = values[2].value_or("");
    view.queue_ms = number_field(values[3], "queue_ms");
    view.render_ms = number_field(values[4], "render_ms");
    view.encode_ms = number_field(values[5], "encode_ms");
    if (values[6]) {
        view.error = protocol::error_code_from_name(*values[6]);
        if (!view.error) {
            throw redis_error("the job record's error is no error code: '" +
                              values[6]->substr(0, 40) + "'");
        }
    }
    view.detail = values[7].value_or("");
    view.tessellation = values[8].value_or("");
    view.shading_error = values[9].value_or("");
    if (values.size() > 10 && values[10] && view.phase == job_phase::done) {
        view.image = std::make_shared<const std::string>(*values[10]);
    }
    if (view.phase == job_phase::done && values.size() > 10 && !view.image) {
        throw redis_error("the job record is done but holds no image");
    }
    return view;
}

} // namespace redis_jobs

} // namespace halfway::server
