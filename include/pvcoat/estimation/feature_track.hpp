// pvcoat/estimation/feature_track.hpp — bounded storage of feature tracks:
// a fixed pool of tracks, each holding at most one undistorted observation
// per (pose clone slot, camera), found by ID through an open-addressing hash
// table (linear probing with backward-shift deletion; Knuth, TAOCP vol. 3,
// Sec. 6.4, Algorithm R). No allocation: capacities are template parameters.
#pragma once

#include <array>
#include <cstdint>

#include "pvcoat/core/types.hpp"

namespace pvcoat::estimation {

/// One pixel measurement of the front end: the same `id` in both cameras is
/// a stereo match; (u, v) are distorted pixels of camera `cam` (0 or 1).
template <typename Scalar>
struct FeatureObservation {
  std::uint64_t id = 0;
  std::uint8_t cam = 0;
  Scalar u = Scalar(0);
  Scalar v = Scalar(0);
};

template <typename Scalar, int MaxClones>
struct FeatureTrack {
  struct Obs {
    Vector2<Scalar> xn = Vector2<Scalar>::Zero();  // undistorted normalised coordinates
    std::uint32_t seq = 0;                           // frame sequence of the clone; 0 = empty
  };
  std::uint64_t id = 0;
  std::uint32_t last_seen_seq = 0;
  std::array<std::array<Obs, 2>, static_cast<std::size_t>(MaxClones)> obs{};

  void clear_observations() {
    for (auto& slot : obs) {
      slot[0].seq = 0;
      slot[1].seq = 0;
    }
  }
};

template <typename Scalar, int MaxClones, int MaxTracks>
class TrackTable {
  static_assert(MaxTracks > 0 && MaxTracks < (1 << 20), "track capacity out of range");

 public:
  using Track = FeatureTrack<Scalar, MaxClones>;

  TrackTable() { clear(); }

  void clear() {
    buckets_.fill(-1);
    n_active_ = 0;
    for (int i = 0; i < MaxTracks; ++i) free_[idx(i)] = MaxTracks - 1 - i;
    n_free_ = MaxTracks;
  }

  int size() const { return n_active_; }
  int capacity() const { return MaxTracks; }
  /// The k-th active track's pool index (0 <= k < size()); order changes on erase.
  int active(int k) const { return active_[idx(k)]; }
  Track& track(int i) { return tracks_[idx(i)]; }
  const Track& track(int i) const { return tracks_[idx(i)]; }

  int find(std::uint64_t id) const {
    std::size_t b = hash(id);
    while (buckets_[b] >= 0) {
      if (tracks_[idx(buckets_[b])].id == id) return buckets_[b];
      b = (b + 1) & kMask;
    }
    return -1;
  }

  /// Pool index of a new empty track with `id`, or -1 when full (id must be new).
  int insert(std::uint64_t id) {
    if (n_free_ == 0) return -1;
    const int i = free_[idx(--n_free_)];
    Track& t = tracks_[idx(i)];
    t.id = id;
    t.last_seen_seq = 0;
    t.clear_observations();
    std::size_t b = hash(id);
    while (buckets_[b] >= 0) b = (b + 1) & kMask;
    buckets_[b] = i;
    pos_[idx(i)] = n_active_;
    active_[idx(n_active_++)] = i;
    return i;
  }

  void erase(int i) {
    // remove from the hash table with backward shift
    std::size_t b = hash(tracks_[idx(i)].id);
    while (buckets_[b] != i) b = (b + 1) & kMask;
    std::size_t hole = b;
    std::size_t j = (hole + 1) & kMask;
    while (buckets_[j] >= 0) {
      const std::size_t home = hash(tracks_[idx(buckets_[j])].id);
      // move j into the hole if its home is not in (hole, j] cyclically
      const bool in_range = hole < j ? (home > hole && home <= j) : (home > hole || home <= j);
      if (!in_range) {
        buckets_[hole] = buckets_[j];
        hole = j;
      }
      j = (j + 1) & kMask;
    }
    buckets_[hole] = -1;
    // remove from the active list (swap with the last)
    const int p = pos_[idx(i)];
    const int last = active_[idx(n_active_ - 1)];
    active_[idx(p)] = last;
    pos_[idx(last)] = p;
    --n_active_;
    free_[idx(n_free_++)] = i;
  }

 private:
  static constexpr std::size_t buckets_for(int n) {
    std::size_t b = 1;
    while (b < static_cast<std::size_t>(2 * n)) b <<= 1;
    return b;
  }
  static constexpr std::size_t kBuckets = buckets_for(MaxTracks);
  static constexpr std::size_t kMask = kBuckets - 1;
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }
  static std::size_t hash(std::uint64_t id) {
    // splitmix64 finaliser (Steele, Lea, Flood, OOPSLA 2014)
    std::uint64_t z = id + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<std::size_t>(z ^ (z >> 31)) & kMask;
  }

  std::array<Track, static_cast<std::size_t>(MaxTracks)> tracks_{};
  std::array<std::int32_t, kBuckets> buckets_{};
  std::array<std::int32_t, static_cast<std::size_t>(MaxTracks)> free_{};
  std::array<std::int32_t, static_cast<std::size_t>(MaxTracks)> active_{};
  std::array<std::int32_t, static_cast<std::size_t>(MaxTracks)> pos_{};
  int n_active_ = 0;
  int n_free_ = 0;
};

}  // namespace pvcoat::estimation
