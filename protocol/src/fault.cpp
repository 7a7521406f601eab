#include <halfway/protocol/fault.hpp>

namespace halfway::protocol {

namespace {

nlohmann::json fault_member(const fault& item) {
    nlohmann::json member{{"code", describe(item.code).name}, {"detail", item.detail}};
    if (item.pointer) {
        member["pointer"] = *item.pointer;
    }
    return member;
}

} // namespace

nlohmann::json problem_document(std::span<const fault> faults) {
    const fault& first = faults.front();
    const error_code_info& info = describe(first.code);
    nlohmann::json document{
        {"type", "/errors/" + std::string(info.name)},
        {"title", info.title},
        {"status", info.http_status},
        {"detail", first.detail},
        {"code", info.name},
    };
    if (first.pointer) {
        document["pointer"] = *first.pointer;
    }
    nlohmann::json all = nlohmann::json::array();
    for (const auto& item : faults) {
        all.push_back(fault_member(item));
    }
    document["errors"] = std::move(all);
    return document;
}

} // namespace halfway::protocol
