#include "encoding/pixel_run_deflate.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <libdeflate.h>
#include <numeric>

namespace halfway::renderer::png {

namespace {

constexpr std::size_t window_bytes = 32768;
constexpr std::size_t min_match = 3;
constexpr std::size_t max_match = 258;
// Tokens per block, as zlib at its default memLevel: each block's Huffman codes follow the
// content of its part of the image (a flat background takes few tokens for many bytes, an
// object many) at a cost of about 60 to 100 bytes of header each.
constexpr std::size_t block_tokens = std::size_t{1} << 14;
// How far ahead of the search the source is asked to fill: small enough to stay in L1/L2 cache
// from filtering to searching, large enough that the cut matches cost nothing measurable.
constexpr std::size_t ready_step_bytes = std::size_t{1} << 15;
constexpr unsigned litlen_symbols = 286;
constexpr unsigned distance_symbols = 30;
constexpr unsigned end_of_block = 256;

// RFC 1951 section 3.2.5.
constexpr std::array<std::uint16_t, 29> length_base{3,  4,  5,  6,   7,   8,   9,   10,  11, 13,
                                                    15, 17, 19, 23,  27,  31,  35,  43,  51, 59,
                                                    67, 83, 99, 115, 131, 163, 195, 227, 258};
constexpr std::array<std::uint8_t, 29> length_extra{0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                                    2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
constexpr std::array<std::uint16_t, 30> distance_base{
    1,   2,   3,   4,   5,   7,    9,    13,   17,   25,   33,   49,   65,    97,    129,
    193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
constexpr std::array<std::uint8_t, 30> distance_extra{0, 0, 0,  0,  1,  1,  2,  2,  3,  3,
                                                      4, 4, 5,  5,  6,  6,  7,  7,  8,  8,
                                                      9, 9, 10, 10, 11, 11, 12, 12, 13, 13};
// The order in which the code length code's lengths are sent.
constexpr std::array<std::uint8_t, 19> code_length_order{16, 17, 18, 0, 8,  7, 9,  6, 10, 5,
                                                         11, 4,  12, 3, 13, 2, 14, 1, 15};

struct symbol_and_extra {
    std::uint16_t symbol;
    std::uint8_t extra_bits;
    std::uint16_t extra_value;
};

symbol_and_extra length_symbol(std::size_t length) {
    unsigned code = 28;
    while (length_base[code] > length) {
        --code;
    }
    return {static_cast<std::uint16_t>(257 + code), length_extra[code],
            static_cast<std::uint16_t>(length - length_base[code])};
}

symbol_and_extra distance_symbol(std::size_t distance) {
    unsigned code = 29;
    while (distance_base[code] > distance) {
        --code;
    }
    return {static_cast<std::uint16_t>(code), distance_extra[code],
            static_cast<std::uint16_t>(distance - distance_base[code])};
}

const std::array<symbol_and_extra, max_match + 1>& length_table() {
    static const auto table = [] {
        std::array<symbol_and_extra, max_match + 1> t{};
        for (std::size_t length = min_match; length <= max_match; ++length) {
            t[length] = length_symbol(length);
        }
        return t;
    }();
    return table;
}

// A token: bits 0..9 hold a literal byte (0..255) or 256 + a match's length (259..514), bits
// 10..11 the index of the match's distance among those tried, or no_distance for a literal. Both
// kinds are written the same way, through two tables, so that writing a block where literals
// and matches alternate unpredictably (a detailed region) takes no branch on the kind.
constexpr unsigned token_distance_shift = 10;
constexpr std::uint32_t no_distance = 3;
constexpr unsigned first_symbols = 256 + max_match + 1;

// The literal/length symbol of each token's first part.
const std::array<std::uint16_t, first_symbols>& first_symbol_table() {
    static const auto table = [] {
        std::array<std::uint16_t, first_symbols> t{};
        for (unsigned byte = 0; byte < 256; ++byte) {
            t[byte] = static_cast<std::uint16_t>(byte);
        }
        for (std::size_t length = min_match; length <= max_match; ++length) {
            t[256 + length] = length_table()[length].symbol;
        }
        return t;
    }();
    return table;
}

// How many bytes from `a` equal those from `b`, at most `limit`. `b` may overlap `a` from
// behind: a deflate match copies byte by byte, so comparing in place is what the decoder sees.
inline __attribute__((always_inline)) std::size_t
match_length(const std::uint8_t* a, const std::uint8_t* b, std::size_t limit) {
    std::size_t n = 0;
    while (n + 8 <= limit) {
        std::uint64_t x = 0;
        std::uint64_t y = 0;
        std::memcpy(&x, a + n, 8);
        std::memcpy(&y, b + n, 8);
        if (x != y) {
            return n + static_cast<std::size_t>(__builtin_ctzll(x ^ y) / 8);
        }
        n += 8;
    }
    while (n < limit && a[n] == b[n]) {
        ++n;
    }
    return n;
}

// The three bytes at p (p[3] must be readable).
std::uint32_t load_u24(const std::uint8_t* p) {
    std::uint32_t v = 0;
    std::memcpy(&v, p, 4);
    return v & 0xffffffu;
}

// Huffman code lengths no longer than `max_bits` for `frequencies` (0 for unused symbols).
// Deterministic: ties are broken by symbol number.
void code_lengths(const std::uint32_t* frequencies, unsigned count, unsigned max_bits,
                  std::uint8_t* lengths) {
    std::fill(lengths, lengths + count, std::uint8_t{0});
    std::array<std::uint16_t, litlen_symbols> used{};
    unsigned m = 0;
    for (unsigned s = 0; s < count; ++s) {
        if (frequencies[s] != 0) {
            used[m++] = static_cast<std::uint16_t>(s);
        }
    }
    if (m == 0) {
        return;
    }
    if (m == 1) {
        lengths[used[0]] = 1;
        return;
    }
    std::stable_sort(used.begin(), used.begin() + m, [&](std::uint16_t a, std::uint16_t b) {
        return frequencies[a] < frequencies[b];
    });
    // Two queues: the sorted leaves, and the internal nodes, made in non-decreasing weight.
    std::array<std::uint64_t, 2 * litlen_symbols> weight{};
    std::array<std::uint16_t, 2 * litlen_symbols> parent{};
    for (unsigned i = 0; i < m; ++i) {
        weight[i] = frequencies[used[i]];
    }
    unsigned next_leaf = 0;
    unsigned next_internal = m;
    unsigned made = m;
    const auto take = [&] {
        if (next_leaf < m &&
            (next_internal == made || weight[next_leaf] <= weight[next_internal])) {
            return next_leaf++;
        }
        return next_internal++;
    };
    for (unsigned k = 0; k + 1 < m; ++k) {
        const unsigned a = take();
        const unsigned b = take();
        weight[made] = weight[a] + weight[b];
        parent[a] = parent[b] = static_cast<std::uint16_t>(made);
        ++made;
    }
    std::array<std::uint8_t, 2 * litlen_symbols> depth{};
    std::array<unsigned, 64> count_by_length{};
    const unsigned root = made - 1;
    depth[root] = 0;
    for (unsigned node = root; node-- > 0;) {
        depth[node] = static_cast<std::uint8_t>(depth[parent[node]] + 1);
    }
    for (unsigned i = 0; i < m; ++i) {
        ++count_by_length[std::min<unsigned>(depth[i], 63)];
    }
    // Length limiting (as miniz does): fold every longer code into max_bits, then shorten the
    // Kraft sum back to exactly 1 by moving codes one level down.
    for (unsigned bits = max_bits + 1; bits < 64; ++bits) {
        count_by_length[max_bits] += count_by_length[bits];
        count_by_length[bits] = 0;
    }
    std::uint64_t kraft = 0;
    for (unsigned bits = 1; bits <= max_bits; ++bits) {
        kraft += std::uint64_t{count_by_length[bits]} << (max_bits - bits);
    }
    while (kraft > (std::uint64_t{1} << max_bits)) {
        --count_by_length[max_bits];
        for (unsigned bits = max_bits - 1; bits > 0; --bits) {
            if (count_by_length[bits] != 0) {
                --count_by_length[bits];
                count_by_length[bits + 1] += 2;
                break;
            }
        }
        --kraft;
    }
    // The rarest symbols (first in `used`) take the longest codes.
    unsigned i = 0;
    for (unsigned bits = max_bits; bits > 0; --bits) {
        for (unsigned c = 0; c < count_by_length[bits]; ++c) {
            lengths[used[i++]] = static_cast<std::uint8_t>(bits);
        }
    }
}

// Canonical codes (RFC 1951 section 3.2.2), bit-reversed: deflate sends Huffman codes from
// their most significant bit into a least-significant-first bit stream.
void canonical_codes(const std::uint8_t* lengths, unsigned count, std::uint16_t* codes) {
    std::array<std::uint16_t, 16> count_by_length{};
    for (unsigned s = 0; s < count; ++s) {
        ++count_by_length[lengths[s]];
    }
    count_by_length[0] = 0;
    std::array<std::uint16_t, 16> next{};
    unsigned code = 0;
    for (unsigned bits = 1; bits < 16; ++bits) {
        code = (code + count_by_length[bits - 1]) << 1;
        next[bits] = static_cast<std::uint16_t>(code);
    }
    for (unsigned s = 0; s < count; ++s) {
        const unsigned bits = lengths[s];
        if (bits == 0) {
            codes[s] = 0;
            continue;
        }
        unsigned c = next[bits]++;
        unsigned reversed = 0;
        for (unsigned b = 0; b < bits; ++b) {
            reversed = (reversed << 1) | (c & 1);
            c >>= 1;
        }
        codes[s] = static_cast<std::uint16_t>(reversed);
    }
}

// Copied into a local for each hot loop (see write_block): a local whose address never escapes
// keeps its fields in registers, where a writer behind a reference would be reloaded after every
// byte stored, since a byte store may alias anything.
class bit_writer {
public:
    explicit bit_writer(std::vector<std::uint8_t>& out) : out_(&out) {}

    // Room for `bytes` more output bytes: put() itself never checks.
    void reserve(std::size_t bytes) {
        const std::size_t at = static_cast<std::size_t>(cursor_ - out_->data());
        if (out_->size() - at < bytes + 8) {
            out_->resize(std::max(out_->size() * 2, at + bytes + 8));
            cursor_ = out_->data() + at;
        }
    }
    void start() { cursor_ = out_->data() + out_->size(); }

    // At most 56 bits between flushes; `value` has no bit at or above `bits`.
    void add(std::uint32_t value, unsigned bits) {
        buffer_ |= std::uint64_t{value} << count_;
        count_ += bits;
    }
    // Writes the whole bytes held, with no branch: the stores are unconditional (8 bytes,
    // little-endian: deflate's bit order) and the cursor moves by what was complete.
    void flush() {
        std::memcpy(cursor_, &buffer_, 8);
        cursor_ += count_ >> 3;
        buffer_ >>= count_ & ~7u;
        count_ &= 7;
    }
    void put(std::uint32_t value, unsigned bits) {
        add(value, bits);
        flush();
    }
    // Pads to a byte and returns the stream's length.
    std::size_t finish() {
        if (count_ > 0) {
            *cursor_++ = static_cast<std::uint8_t>(buffer_);
        }
        count_ = 0;
        buffer_ = 0;
        return static_cast<std::size_t>(cursor_ - out_->data());
    }

private:
    std::vector<std::uint8_t>* out_;
    std::uint8_t* cursor_ = nullptr;
    std::uint64_t buffer_ = 0;
    unsigned count_ = 0;
};

// Some decoders (zlib's inflate for the code length code) refuse an incomplete code, which is
// what a single used symbol gives: a second one is made up.
void ensure_two_symbols(std::uint32_t* frequencies, unsigned count) {
    unsigned used = 0;
    for (unsigned s = 0; s < count; ++s) {
        used += frequencies[s] != 0 ? 1 : 0;
    }
    for (unsigned s = 0; used < 2 && s < count; ++s) {
        if (frequencies[s] == 0) {
            frequencies[s] = 1;
            ++used;
        }
    }
}

struct block {
    std::vector<std::uint32_t> tokens = std::vector<std::uint32_t>(block_tokens);
    std::size_t count = 0;
    std::array<std::uint32_t, litlen_symbols> litlen_freq{};
    // Matches per distance index (the last slot counts literals, unused).
    std::array<std::uint32_t, no_distance + 1> distance_index_freq{};
};

void write_block(block& b, const std::array<symbol_and_extra, 3>& distance_of, bool last,
                 bit_writer& bits) {
    auto& litlen_freq = b.litlen_freq;
    std::array<std::uint32_t, distance_symbols> distance_freq{};
    for (std::size_t k = 0; k < no_distance; ++k) {
        distance_freq[distance_of[k].symbol] += b.distance_index_freq[k];
    }
    litlen_freq[end_of_block] = 1;
    ensure_two_symbols(litlen_freq.data(), litlen_symbols);
    ensure_two_symbols(distance_freq.data(), distance_symbols);
    std::array<std::uint8_t, litlen_symbols + distance_symbols> lengths{};
    code_lengths(litlen_freq.data(), litlen_symbols, 15, lengths.data());
    code_lengths(distance_freq.data(), distance_symbols, 15, lengths.data() + litlen_symbols);
    unsigned hlit = litlen_symbols;
    while (hlit > 257 && lengths[hlit - 1] == 0) {
        --hlit;
    }
    unsigned hdist = distance_symbols;
    while (hdist > 1 && lengths[litlen_symbols + hdist - 1] == 0) {
        --hdist;
    }
    // The code lengths of both alphabets as one sequence, run-length coded (16, 17, 18).
    std::array<std::uint8_t, litlen_symbols + distance_symbols> sequence{};
    std::copy_n(lengths.begin(), hlit, sequence.begin());
    std::copy_n(lengths.begin() + litlen_symbols, hdist, sequence.begin() + hlit);
    const unsigned sequence_length = hlit + hdist;
    struct rle_item {
        std::uint8_t symbol, extra;
    };
    std::array<rle_item, litlen_symbols + distance_symbols> rle{};
    unsigned rle_count = 0;
    std::array<std::uint32_t, 19> code_length_freq{};
    for (unsigned i = 0; i < sequence_length;) {
        const std::uint8_t value = sequence[i];
        unsigned run = 1;
        while (i + run < sequence_length && sequence[i + run] == value) {
            ++run;
        }
        unsigned left = run;
        if (value == 0) {
            while (left >= 11) {
                const unsigned n = std::min(left, 138u);
                rle[rle_count++] = {18, static_cast<std::uint8_t>(n - 11)};
                left -= n;
            }
            if (left >= 3) {
                rle[rle_count++] = {17, static_cast<std::uint8_t>(left - 3)};
                left = 0;
            }
        } else {
            rle[rle_count++] = {value, 0};
            --left;
            while (left >= 3) {
                const unsigned n = std::min(left, 6u);
                rle[rle_count++] = {16, static_cast<std::uint8_t>(n - 3)};
                left -= n;
            }
        }
        for (; left > 0; --left) {
            rle[rle_count++] = {value, 0};
        }
        i += run;
    }
    for (unsigned i = 0; i < rle_count; ++i) {
        ++code_length_freq[rle[i].symbol];
    }
    ensure_two_symbols(code_length_freq.data(), 19);
    std::array<std::uint8_t, 19> code_length_lengths{};
    code_lengths(code_length_freq.data(), 19, 7, code_length_lengths.data());
    std::array<std::uint16_t, 19> code_length_codes{};
    canonical_codes(code_length_lengths.data(), 19, code_length_codes.data());
    unsigned hclen = 19;
    while (hclen > 4 && code_length_lengths[code_length_order[hclen - 1]] == 0) {
        --hclen;
    }
    std::array<std::uint16_t, litlen_symbols> litlen_codes{};
    std::array<std::uint16_t, distance_symbols> distance_codes{};
    canonical_codes(lengths.data(), litlen_symbols, litlen_codes.data());
    canonical_codes(lengths.data() + litlen_symbols, distance_symbols, distance_codes.data());

    // The block's exact size in bits, but for the header (at most 17 + 19 * 3 + 316 * 14 bits).
    std::uint64_t body_bits = 0;
    for (unsigned s = 0; s < litlen_symbols; ++s) {
        body_bits +=
            std::uint64_t{litlen_freq[s]} * (lengths[s] + (s > 256 ? length_extra[s - 257] : 0));
    }
    for (unsigned s = 0; s < distance_symbols; ++s) {
        body_bits +=
            std::uint64_t{distance_freq[s]} * (lengths[litlen_symbols + s] + distance_extra[s]);
    }
    bits.reserve(static_cast<std::size_t>(body_bits / 8) + 600);
    bits.put(last ? 1 : 0, 1);
    bits.put(2, 2); // dynamic Huffman codes
    bits.put(hlit - 257, 5);
    bits.put(hdist - 1, 5);
    bits.put(hclen - 4, 4);
    for (unsigned i = 0; i < hclen; ++i) {
        bits.put(code_length_lengths[code_length_order[i]], 3);
    }
    static constexpr std::array<std::uint8_t, 19> rle_extra_bits{0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                                                 0, 0, 0, 0, 0, 0, 2, 3, 7};
    for (unsigned i = 0; i < rle_count; ++i) {
        const auto [symbol, extra] = rle[i];
        bits.put(code_length_codes[symbol], code_length_lengths[symbol]);
        if (rle_extra_bits[symbol] != 0) {
            bits.put(extra, rle_extra_bits[symbol]);
        }
    }
    // Each token's first part (a literal's code, or a length's code with its extra bits) and its
    // second (a distance's code with its extra bits, or nothing).
    std::array<std::uint32_t, first_symbols> first_codes{};
    std::array<std::uint8_t, first_symbols> first_bits{};
    for (unsigned byte = 0; byte < 256; ++byte) {
        first_codes[byte] = litlen_codes[byte];
        first_bits[byte] = lengths[byte];
    }
    const auto& lengths_of = length_table();
    for (std::size_t length = min_match; length <= max_match; ++length) {
        const symbol_and_extra e = lengths_of[length];
        first_codes[256 + length] = litlen_codes[e.symbol] | std::uint32_t{e.extra_value}
                                                                 << lengths[e.symbol];
        first_bits[256 + length] = static_cast<std::uint8_t>(lengths[e.symbol] + e.extra_bits);
    }
    std::array<std::uint32_t, no_distance + 1> second_codes{};
    std::array<std::uint8_t, no_distance + 1> second_bits{};
    for (std::size_t k = 0; k < no_distance; ++k) {
        const symbol_and_extra e = distance_of[k];
        const unsigned code_bits = lengths[litlen_symbols + e.symbol];
        second_codes[k] = distance_codes[e.symbol] | std::uint32_t{e.extra_value} << code_bits;
        second_bits[k] = static_cast<std::uint8_t>(code_bits + e.extra_bits);
    }
    bit_writer local = bits;
    const std::uint32_t* tokens = b.tokens.data();
    const std::size_t count = b.count;
    const std::size_t matches =
        b.distance_index_freq[0] + b.distance_index_freq[1] + b.distance_index_freq[2];
    // A token with no branch on its kind: two lookups and a flush, at most
    // 7 + (15 + 5) + (15 + 13) = 55 bits before it.
    const auto put_token = [&](std::uint32_t t) {
        const std::uint32_t first = t & ((1u << token_distance_shift) - 1);
        const std::uint32_t k = t >> token_distance_shift;
        local.add(first_codes[first], first_bits[first]);
        local.add(second_codes[k], second_bits[k]);
        local.flush();
    };
    if (matches * 16 <= count) {
        // Nearly all literals (noise, grain): a branch on the kind is predicted right, and two
        // tokens fit between flushes when each match flushes before its distance (at most
        // 7 + 20 + 28 bits).
        std::size_t n = 0;
        for (; n + 2 <= count; n += 2) {
            for (std::size_t j = n; j < n + 2; ++j) {
                const std::uint32_t t = tokens[j];
                const std::uint32_t first = t & ((1u << token_distance_shift) - 1);
                local.add(first_codes[first], first_bits[first]);
                if ((t >> token_distance_shift) != no_distance) {
                    local.flush();
                    local.add(second_codes[t >> token_distance_shift],
                              second_bits[t >> token_distance_shift]);
                }
            }
            local.flush();
        }
        for (; n < count; ++n) {
            put_token(tokens[n]);
        }
    } else {
        for (std::size_t n = 0; n < count; ++n) {
            put_token(tokens[n]);
        }
    }
    bits = local;
    bits.put(litlen_codes[end_of_block], lengths[end_of_block]);
}

} // namespace

void pixel_run_deflate(const std::uint8_t* data, std::size_t size, std::size_t pixel_bytes,
                       std::size_t row_bytes, filtered_source* source,
                       std::vector<std::uint8_t>& out) {
    out.clear();
    out.reserve(size / 8 + 1024);
    out.push_back(0x78); // CM 8 (deflate), CINFO 7 (32 KiB window)
    out.push_back(0x01); // FLEVEL 0 (fastest), FCHECK: 0x7801 is a multiple of 31
    // Distances tried, shortest first (a tie keeps the first); duplicates and those beyond the
    // window dropped.
    std::array<std::size_t, 3> distances{1, pixel_bytes, row_bytes};
    std::size_t distance_count = 0;
    for (const std::size_t d : {std::size_t{1}, pixel_bytes, row_bytes}) {
        if (d >= 1 && d <= window_bytes &&
            std::find(distances.begin(), distances.begin() + distance_count, d) ==
                distances.begin() + distance_count) {
            distances[distance_count++] = d;
        }
    }
    std::array<symbol_and_extra, 3> distance_of{};
    for (std::size_t k = 0; k < distance_count; ++k) {
        distance_of[k] = distance_symbol(distances[k]);
    }
    bit_writer bits(out);
    bits.start();
    thread_local block b;
    const auto& first_symbol = first_symbol_table();
    // data[0, ready) is final and in the Adler-32; the source is asked for more before a match
    // could read past `ready`, so the tokens are those of the whole image at once.
    std::size_t ready = source == nullptr ? size : 0;
    std::uint32_t adler = source == nullptr ? libdeflate_adler32(1, data, size) : 1;
    const auto advance = [&](std::size_t at_least) {
        const std::size_t now_ready = std::min(size, source->make_ready(at_least));
        adler = libdeflate_adler32(adler, data + ready, now_ready - ready);
        ready = now_ready;
    };
    std::size_t i = 0;
    do {
        b.litlen_freq.fill(0);
        // Locals, not b's fields, in the loop: see bit_writer.
        std::uint32_t* const tokens = b.tokens.data();
        std::uint32_t* const litlen_freq = b.litlen_freq.data();
        // In registers, not an array indexed by the distance: a run of matches at one distance
        // would otherwise increment one memory word, each increment waiting for the last.
        std::uint32_t matches_at_0 = 0;
        std::uint32_t matches_at_1 = 0;
        std::uint32_t matches_at_2 = 0;
        std::size_t count = 0;
        const auto emit = [&](std::size_t best_length, std::size_t best_index) {
            if (best_length >= min_match) {
                const auto first = static_cast<std::uint32_t>(256 + best_length);
                tokens[count++] = first | static_cast<std::uint32_t>(best_index)
                                              << token_distance_shift;
                ++litlen_freq[first_symbol[first]];
                matches_at_0 += best_index == 0 ? 1 : 0;
                matches_at_1 += best_index == 1 ? 1 : 0;
                matches_at_2 += best_index == 2 ? 1 : 0;
                i += best_length;
            } else {
                tokens[count++] = data[i] | no_distance << token_distance_shift;
                ++litlen_freq[data[i]];
                ++i;
            }
        };
        while (i < size && count < block_tokens) {
            if (ready - i < max_match && ready < size) {
                advance(i + ready_step_bytes);
            }
            // The common case in a loop of its own, unrolled, with no bound to check but the
            // block's: three distances, all behind i, a whole maximal match ready ahead. Three
            // bytes are compared at once first: most positions of a detailed region match at no
            // distance, and a full comparison for each would cost more than all the rest.
            const std::size_t fast_end = ready >= max_match ? ready - max_match : 0;
            if (distance_count == 3 && i >= distances[2] && i < fast_end) {
                const std::size_t d0 = distances[0];
                const std::size_t d1 = distances[1];
                const std::size_t d2 = distances[2];
                while (i < fast_end && count < block_tokens) {
                    const std::uint8_t* here = data + i;
                    const std::uint32_t head = load_u24(here);
                    std::size_t best_length = 0;
                    std::size_t best_index = 0;
                    if (load_u24(here - d0) == head) {
                        best_length = match_length(here, here - d0, max_match);
                    }
                    if (best_length < max_match && load_u24(here - d1) == head &&
                        here[best_length] == (here - d1)[best_length]) {
                        const std::size_t length = match_length(here, here - d1, max_match);
                        if (length > best_length) {
                            best_length = length;
                            best_index = 1;
                        }
                    }
                    if (best_length < max_match && load_u24(here - d2) == head &&
                        here[best_length] == (here - d2)[best_length]) {
                        const std::size_t length = match_length(here, here - d2, max_match);
                        if (length > best_length) {
                            best_length = length;
                            best_index = 2;
                        }
                    }
                    emit(best_length, best_index);
                }
                continue;
            }
            const std::size_t limit = std::min(max_match, ready - i);
            std::size_t best_length = 0;
            std::size_t best_index = 0;
            for (std::size_t k = 0; k < distance_count && distances[k] <= i; ++k) {
                const std::size_t length = match_length(data + i, data + i - distances[k], limit);
                if (length > best_length) {
                    best_length = length;
                    best_index = k;
                }
            }
            emit(best_length, best_index);
        }
        b.count = count;
        b.distance_index_freq = {matches_at_0, matches_at_1, matches_at_2, 0};
        write_block(b, distance_of, i >= size, bits);
    } while (i < size);
    const std::size_t length = bits.finish();
    out.resize(length);
    for (int shift = 24; shift >= 0; shift -= 8) {
        out.push_back(static_cast<std::uint8_t>(adler >> shift));
    }
}

} // namespace halfway::renderer::png
