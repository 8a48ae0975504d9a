// Place recognition: which stored keyframes look like a query, from their binary ORB
// descriptors alone. Serves relocalisation (all maps), loop detection (the current map, less
// the query's covisible keyframes) and merge detection (older maps).
//
// Every stored descriptor is in OpenCV FLANN's LSH hash tables (cvflann::lsh::LshTable:
// locality-sensitive hashing on a random sample of the descriptor's bits, one sample per
// table). A query descriptor looks up its own bucket in each table; the stored descriptors
// there within max_hamming are its matches, and it votes once for every keyframe holding one.
// A vote is weighted by how rare that match is (the log of live keyframes over keyframes
// matched), so descriptors seen everywhere count little; buckets far fuller than the rest (a
// descriptor common to every place) are passed over. The cost of a query grows with the
// matches it finds, not with the keyframes stored.
//
// Keyframes are added to the tables in place. The key length follows the number of stored
// descriptors (log2 of it plus extra_key_bits) so that a bucket holds few of them: when the
// descriptors have doubled since the tables were built, or when removed ones outnumber the
// live, the tables are rebuilt (amortised: each descriptor is re-hashed O(1) times; the
// rebuild itself takes ~1 s at a million descriptors, in the caller's thread).
//
// Deterministic: the LSH bit samples are drawn from OpenCV's generator seeded with `seed` and
// the rebuild count (the caller's OpenCV random stream is left as it was), and candidates are
// ranked by score, then by id.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "bimslam/slam/features.h"
#include "bimslam/slam/map.h"

namespace bimslam::slam {

struct KeyFrameDatabaseOptions {
  // Descriptors of a keyframe kept, spread evenly over the ones given (callers pass those with
  // map points). Bounds memory.
  int max_descriptors_per_keyframe = 500;
  // Query descriptors used, spread evenly over the ones given (the query's cost is linear in it).
  int max_query_descriptors = 200;
  // A stored descriptor is a match at most this Hamming distance (of 256 bits): ORB-SLAM's
  // TH_LOW, the distance its relocalisation and loop searches accept.
  int max_hamming = 50;
  // LSH tables, and probes of keys differing in up to this many bits (0: the own key only).
  int lsh_tables = 8;
  int lsh_multi_probe_level = 0;
  // Key bits: log2 of the stored descriptors plus extra_key_bits, within [min, max]. ORB bits
  // are biased and correlated, so buckets fill far more than for random bits; extra bits empty
  // them, at the cost of missing more matches at larger distances.
  int extra_key_bits = 2;
  int min_key_bits = 10;
  int max_key_bits = 26;
  // Buckets holding more descriptors than this are passed over (see above).
  int max_bucket_rows = 64;
  std::uint64_t seed = 1;
  std::vector<std::string> Validate() const;
};

// Which keyframes a query may return.
struct PlaceQuery {
  std::optional<int> map;         // only keyframes of this map; nullopt: every map
  std::set<KeyFrameId> excluded;  // never these (the query itself, its covisible keyframes)
  int max_candidates = 10;
  int min_votes = 1;  // query descriptors matched in the candidate, at least
};

struct PlaceCandidate {
  KeyFrameId keyframe = kNoId;
  int map = 0;
  int votes = 0;       // query descriptors with a match in this keyframe
  double score = 0.0;  // the votes weighted by rarity (see above); ranks the candidates
};

class KeyFrameDatabase {
 public:
  // Throws std::invalid_argument for invalid options.
  explicit KeyFrameDatabase(const KeyFrameDatabaseOptions& options = {});
  ~KeyFrameDatabase();
  KeyFrameDatabase(KeyFrameDatabase&&) noexcept;
  KeyFrameDatabase& operator=(KeyFrameDatabase&&) noexcept;

  // Stores a keyframe of map `map`. Throws std::invalid_argument for an id already stored.
  void Add(KeyFrameId keyframe, int map, const std::vector<Descriptor>& descriptors);
  // Forgets a keyframe (a culled one); unknown ids are ignored.
  void Remove(KeyFrameId keyframe);
  // Removes, in ascending id order, every stored keyframe `keep` says no to (a database kept
  // in step with a map: the keyframes the map has culled).
  void Retain(const std::function<bool(KeyFrameId)>& keep);
  bool Contains(KeyFrameId keyframe) const;
  int size() const;      // live keyframes
  int rebuilds() const;  // times the tables were built
  int key_bits() const;  // of the tables now (0 before the first keyframe)

  // What a query cost, for benchmarks.
  struct QueryStats {
    int descriptors = 0;             // query descriptors used
    std::int64_t rows_examined = 0;  // stored descriptors compared
    std::int64_t rows_within = 0;    // of them within max_hamming
    std::int64_t buckets_skipped = 0;
  };
  // Candidates best first (score, then lower id), at most query.max_candidates.
  std::vector<PlaceCandidate> Query(const std::vector<Descriptor>& descriptors, const PlaceQuery& query,
                                    QueryStats* stats = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bimslam::slam
