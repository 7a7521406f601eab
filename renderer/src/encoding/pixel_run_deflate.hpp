#pragma once

// A deflate encoder specialised for filtered rendered frames (RFC 1950 zlib stream of RFC 1951
// dynamic-Huffman blocks). A general LZ77 encoder hashes every position to find repeats
// anywhere in a 32 KiB window; in a filtered render the repeats that matter sit at three fixed
// distances: 1 (a run of one byte: the zeros of a flat region under the "up" filter), one pixel
// (a run of one filtered pixel: a smooth gradient's constant residual) and one row (a residual
// row like the one above). Only those three are tried, by direct comparison, so there is no hash
// table to fill and no chain to walk; each block then gets its own Huffman codes.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace halfway::renderer::png {

// Fills `data` as the encoder reaches it, so that each part is filtered, searched and checksummed
// while it is in cache rather than in three passes over the whole image.
class filtered_source {
public:
    virtual ~filtered_source() = default;
    // Makes data[0, n) final for some n >= min(at_least, size) and returns n.
    virtual std::size_t make_ready(std::size_t at_least) = 0;
};

// Writes the zlib stream of data[0, size) into `out`. `pixel_bytes` is the filter's bytes per
// pixel and `row_bytes` the length of one filtered row including its filter type byte; both only
// steer the search (any data gives a valid stream). Without a source all of data is final.
// Deterministic: the same input gives the same bytes.
void pixel_run_deflate(const std::uint8_t* data, std::size_t size, std::size_t pixel_bytes,
                       std::size_t row_bytes, filtered_source* source,
                       std::vector<std::uint8_t>& out);

} // namespace halfway::renderer::png
