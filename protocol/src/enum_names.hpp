#pragma once

#include <halfway/protocol/scene.hpp>

#include <array>
#include <span>
#include <string_view>

namespace halfway::protocol {

// The wire spelling of every enumerated scene field, read by the parser and written by the
// canonical form from this one table.
template <typename Enum>
struct enum_name {
    std::string_view name;
    Enum value;
};

inline constexpr std::array projection_names{
    enum_name<projection_kind>{"perspective", projection_kind::perspective},
    enum_name<projection_kind>{"orthographic", projection_kind::orthographic}};
inline constexpr std::array shading_names{
    enum_name<shading_mode>{"vertex", shading_mode::vertex},
    enum_name<shading_mode>{"fragment", shading_mode::fragment}};
inline constexpr std::array model_names{
    enum_name<lighting_model>{"blinn-phong", lighting_model::blinn_phong},
    enum_name<lighting_model>{"phong", lighting_model::phong}};
inline constexpr std::array frame_names{enum_name<light_frame>{"world", light_frame::world},
                                        enum_name<light_frame>{"eye", light_frame::eye}};
inline constexpr std::array normals_mode_names{
    enum_name<normals_mode>{"smooth", normals_mode::smooth},
    enum_name<normals_mode>{"flat", normals_mode::flat}};
inline constexpr std::array compression_names{
    enum_name<compression_preset>{"fast", compression_preset::fast},
    enum_name<compression_preset>{"balanced", compression_preset::balanced},
    enum_name<compression_preset>{"small", compression_preset::small}};

template <typename Enum, std::size_t N>
constexpr std::string_view name_of(const std::array<enum_name<Enum>, N>& table, Enum value) {
    for (const auto& entry : table) {
        if (entry.value == value) {
            return entry.name;
        }
    }
    return {};
}

} // namespace halfway::protocol
