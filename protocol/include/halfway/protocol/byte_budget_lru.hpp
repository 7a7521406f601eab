#pragma once

// A container, not a scene type: values by key within a byte budget, the least recently used
// first out. It lives in protocol/ only because that is the lowest layer every cache can
// include. What an entry is charged is its owner's business (insert() takes the bytes); the
// container adds them up and evicts. Every byte-bounded cache of the daemon is one: the mesh
// cache and the mesh store (protocol/), each worker's geometry cache (renderer/), the result
// cache and the ended jobs of the job store (server/).
//
// - find() marks the entry it finds as the most recently used.
// - insert() of a key already held changes nothing, not even the order of use.
// - insert() makes room by evicting the least recently used entries. What happens to an entry
//   larger than the whole budget is the owner's choice (oversized_entry); under `refuse` a
//   budget of 0 keeps nothing.
// - An evicted entry is handed to insert()'s on_evict after it has left the container, so the
//   callback may release what the value holds and may use the container.
// - Lookups take whatever Hash and Eq accept: with transparent ones (string_hash and
//   std::equal_to<> for std::string keys) a std::string_view finds an entry and no key is
//   built to look one up. Each key is stored once.
//
// Not thread-safe: each owner guards it with its own mutex. A pointer find() returns stays
// valid until its entry is evicted, erased or cleared.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <iterator>
#include <list>
#include <optional>
#include <string_view>
#include <unordered_set>
#include <utility>

namespace halfway::protocol {

// What insert() does with an entry whose bytes alone exceed the budget.
enum class oversized_entry {
    refuse,     // not kept, and nothing is evicted for it
    keep_alone, // kept, after every other entry has been evicted
};

// Hashes std::string keys so that a std::string_view looks them up without a copy.
struct string_hash {
    using is_transparent = void;
    std::size_t operator()(std::string_view text) const noexcept {
        return std::hash<std::string_view>{}(text);
    }
};

// The on_evict that releases nothing beyond the value itself.
struct ignore_evicted {
    template <class Key, class Value>
    void operator()(const Key& /*key*/, Value& /*value*/) const noexcept {}
};

template <class Key, class Value, class Hash = std::hash<Key>, class Eq = std::equal_to<>>
class byte_budget_lru {
public:
    explicit byte_budget_lru(std::uint64_t budget_bytes,
                             oversized_entry oversized = oversized_entry::refuse)
        : budget_(budget_bytes), oversized_(oversized) {}
    byte_budget_lru(const byte_budget_lru&) = delete;
    byte_budget_lru& operator=(const byte_budget_lru&) = delete;

    // The value under `key`, now the most recently used; null if none.
    template <class K>
    Value* find(const K& key) {
        const auto found = index_.find(key);
        if (found == index_.end()) {
            return nullptr;
        }
        by_use_.splice(by_use_.end(), by_use_, *found);
        return &(*found)->value;
    }

    // Keeps `value` under `key`, charged `bytes`, as the most recently used, after evicting
    // the least recently used entries until it fits; on_evict(key, value) sees each evicted
    // entry. False, and nothing changes, if the key is held already or the entry is refused.
    template <class K, class OnEvict = ignore_evicted>
    bool insert(K&& key, Value value, std::uint64_t bytes, OnEvict&& on_evict = {}) {
        if (oversized_ == oversized_entry::refuse && !fits_alone(bytes)) {
            return false;
        }
        if (index_.find(key) != index_.end()) {
            return false;
        }
        while (!by_use_.empty() && bytes_ + bytes > budget_) {
            evict_least_recent(on_evict);
        }
        by_use_.push_back(entry{Key(std::forward<K>(key)), std::move(value), bytes});
        try {
            index_.insert(std::prev(by_use_.end()));
        } catch (...) {
            by_use_.pop_back();
            throw;
        }
        bytes_ += bytes;
        return true;
    }

    // Removes the entry under `key`; its value, or nullopt if none.
    template <class K>
    std::optional<Value> erase(const K& key) {
        const auto found = index_.find(key);
        if (found == index_.end()) {
            return std::nullopt;
        }
        const position at = *found;
        index_.erase(found);
        bytes_ -= at->bytes;
        std::optional<Value> value(std::move(at->value));
        by_use_.erase(at);
        return value;
    }

    void clear() {
        index_.clear();
        by_use_.clear();
        bytes_ = 0;
    }

    // The bytes the entries held now are charged.
    std::uint64_t bytes() const { return bytes_; }
    std::size_t size() const { return by_use_.size(); }
    std::uint64_t budget() const { return budget_; }

private:
    struct entry {
        Key key;
        Value value;
        std::uint64_t bytes = 0;
    };
    using use_order = std::list<entry>;
    using position = typename use_order::iterator;

    // The index holds positions in by_use_ and hashes and compares them by their keys; a
    // lookup passes its key as it came.
    struct index_hash {
        using is_transparent = void;
        [[no_unique_address]] Hash hash;
        std::size_t operator()(const position& at) const { return hash(at->key); }
        template <class K>
        std::size_t operator()(const K& key) const {
            return hash(key);
        }
    };
    struct index_eq {
        using is_transparent = void;
        [[no_unique_address]] Eq eq;
        bool operator()(const position& a, const position& b) const { return eq(a->key, b->key); }
        template <class K>
        bool operator()(const K& key, const position& at) const {
            return eq(key, at->key);
        }
        template <class K>
        bool operator()(const position& at, const K& key) const {
            return eq(at->key, key);
        }
    };

    bool fits_alone(std::uint64_t bytes) const { return budget_ > 0 && bytes <= budget_; }

    template <class OnEvict>
    void evict_least_recent(OnEvict& on_evict) {
        index_.erase(by_use_.begin());
        bytes_ -= by_use_.front().bytes;
        use_order evicted;
        evicted.splice(evicted.end(), by_use_, by_use_.begin());
        on_evict(std::as_const(evicted.front().key), evicted.front().value);
    }

    const std::uint64_t budget_;
    const oversized_entry oversized_;
    use_order by_use_; // least recently used first
    std::unordered_set<position, index_hash, index_eq> index_;
    std::uint64_t bytes_ = 0;
};

} // namespace halfway::protocol
