#include "endpoints/endpoints.hpp"

#include <halfway/server/endpoints/halfway_routes.hpp>
#include <halfway/server/http/cors.hpp>
#include <halfway/server/http/http_negotiation.hpp>

#include <algorithm>

namespace halfway::server {

namespace {

using verb = http::verb;

// The one POST route whose bodies are not all scenes (endpoints::mesh_media_type_refusal).
constexpr std::string_view meshes_route = "/v1/meshes";

// The request_handler of the daemon: the route table and the state it answers from.
class halfway_handler : public request_handler {
public:
    explicit halfway_handler(std::shared_ptr<app_state> state)
        : state_(std::move(state)), routes_(halfway_routes(state_)) {}

    std::string next_request_id() const override { return state_->next_request_id(); }
    bool draining() const override { return state_->draining.load(); }
    std::optional<refusal> screen(const http_request& headers) const override {
        // The answers dispatch and the POST handlers would give, decided from the headers: only
        // the POST routes take a body, and only a JSON one.
        const auto version = headers.version();
        const std::string_view target = headers.target();
        const auto path = target.substr(0, target.find('?'));
        const auto found = routes_.find(path);
        if (!found) {
            return refusal{problem_response(protocol::error_code::not_found,
                                            "no resource at " + std::string(path), version),
                           "other"};
        }
        const auto& served = *found->matched;
        const auto& methods = served.methods;
        if (std::find(methods.begin(), methods.end(), headers.method()) == methods.end()) {
            auto answer = problem_response(protocol::error_code::method_not_allowed,
                                           std::string(headers.method_string()) +
                                               " is not allowed on " + served.label,
                                           version);
            answer.set(http::field::allow, route_table::allow(served));
            return refusal{std::move(answer), served.label};
        }
        if (headers.method() != verb::post) {
            return refusal{problem_response(protocol::error_code::invalid_value,
                                            std::string(headers.method_string()) + " " +
                                                served.label + " takes no request body",
                                            version),
                           served.label};
        }
        if (served.label == meshes_route) {
            if (auto why = endpoints::mesh_media_type_refusal(*state_,
                                                              headers[http::field::content_type])) {
                return refusal{problem_response(protocol::error_code::unsupported_media_type,
                                                std::move(*why), version),
                               served.label};
            }
        } else if (!is_json_media_type(headers[http::field::content_type])) {
            return refusal{problem_response(protocol::error_code::unsupported_media_type,
                                            "a scene is sent as Content-Type: application/json",
                                            version),
                           served.label};
        }
        return std::nullopt;
    }
    void handle(exchange_ptr request) const override { routes_.dispatch(request); }
    void answered(std::string_view route, unsigned status, double ms) const override {
        // Every 404 is "other", whatever the path: unknown ids do not grow the label set.
        state_->metrics.count_request(status == 404 ? std::string_view("other") : route, status,
                                      ms);
    }
    void connections_changed(int change) const override { state_->metrics.add_connections(change); }
    void decorate(std::string_view origin, response& answer) const override {
        add_cors_headers(state_->config.cors_origins, origin, answer);
    }

private:
    std::shared_ptr<app_state> state_;
    route_table routes_;
};

} // namespace

route_table halfway_routes(const std::shared_ptr<app_state>& state) {
    namespace ep = endpoints;
    // A handler for a route that needs neither the state nor a parameter.
    const auto plain = [](void (*handler)(const exchange_ptr&)) {
        return [handler](const exchange_ptr& exchanged, const route_parameters&) {
            handler(exchanged);
        };
    };
    // One that needs the state.
    const auto stateful = [state](void (*handler)(const ep::state_ptr&, const exchange_ptr&)) {
        return [state, handler](const exchange_ptr& exchanged, const route_parameters&) {
            handler(state, exchanged);
        };
    };
    // One that needs the state and the {id}.
    const auto with_id = [state](void (*handler)(const ep::state_ptr&, const exchange_ptr&,
                                                 std::string_view)) {
        return [state, handler](const exchange_ptr& exchanged, const route_parameters& parameters) {
            handler(state, exchanged, parameters.id);
        };
    };
    std::vector<route> routes{
        {{verb::post}, "/v1/render", "/v1/render", stateful(ep::render)},
        {{verb::post}, "/v1/jobs", "/v1/jobs", stateful(ep::post_job)},
        {{verb::get, verb::head, verb::delete_},
         "/v1/jobs/{id}",
         "/v1/jobs/{id}",
         with_id(ep::job)},
        {{verb::get, verb::head},
         "/v1/jobs/{id}/image",
         "/v1/jobs/{id}/image",
         with_id(ep::job_image)},
        {{verb::post},
         std::string(meshes_route),
         std::string(meshes_route),
         stateful(ep::post_mesh)},
        {{verb::get, verb::head, verb::delete_},
         "/v1/meshes/{id}",
         "/v1/meshes/{id}",
         with_id(ep::mesh)},
        {{verb::get, verb::head}, "/healthz", "/healthz", plain(ep::healthz)},
        {{verb::get, verb::head}, "/readyz", "/readyz", stateful(ep::readyz)},
        {{verb::get, verb::head}, "/v1/info", "/v1/info", stateful(ep::info)},
        {{verb::get, verb::head},
         "/v1/scene.schema.json",
         "/v1/scene.schema.json",
         plain(ep::scene_schema)},
        {{verb::get, verb::head},
         "/v1/default-scene.json",
         "/v1/default-scene.json",
         plain(ep::default_scene)},
        {{verb::get, verb::head}, "/metrics", "/metrics", stateful(ep::metrics)},
        {{verb::get, verb::head}, "/v1/openapi.json", "/v1/openapi.json", plain(ep::openapi)},
        {{verb::get, verb::head},
         "/errors/{code}",
         "/errors/{code}",
         [](const exchange_ptr& exchanged, const route_parameters& parameters) {
             ep::error_page(exchanged, parameters.id);
         }},
    };
    // OPTIONS (a CORS preflight) only where an origin may call: otherwise it stays 405.
    preflight_handler preflight;
    if (!state->config.cors_origins.empty()) {
        preflight = [](const exchange_ptr& exchanged, const route& served) {
            exchanged->respond(preflight_response(served, exchanged->version()));
        };
    }
    return route_table(
        std::move(routes),
        [state](const exchange_ptr& exchanged, const route_parameters&) {
            ep::static_file_or_not_found(state, exchanged);
        },
        std::move(preflight));
}

nlohmann::json describe_routes(const server_config& config) {
    // The state is made, not started: no worker thread, no GL context.
    const auto table = halfway_routes(std::make_shared<app_state>(config));
    nlohmann::json described = nlohmann::json::object();
    for (const auto& served : table.routes()) {
        auto& methods = described[served.pattern] = nlohmann::json::array();
        for (const auto method : served.methods) {
            methods.push_back(std::string(http::to_string(method)));
        }
    }
    return described;
}

std::shared_ptr<const request_handler> make_request_handler(std::shared_ptr<app_state> state) {
    return std::make_shared<const halfway_handler>(std::move(state));
}

} // namespace halfway::server
