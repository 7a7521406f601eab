#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

namespace halfway::protocol {

// Where the value of objects[object].mesh lies in a scene's JSON text: [begin, end).
struct mesh_span {
    std::size_t object = 0;
    std::size_t begin = 0;
    std::size_t end = 0;
};

// The mesh values of a scene's top-level "objects" array, found by a scan of the text's
// structure (strings, brackets, commas) that checks nothing else: the parse that follows does.
// Empty when the text is not shaped like a scene, or an object names "mesh" twice. About a
// nanosecond a byte, against the parser's tens.
std::vector<mesh_span> find_mesh_spans(std::string_view text);

} // namespace halfway::protocol
