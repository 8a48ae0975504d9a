#include "loop/keyframe_database.h"

#include <opencv2/core.hpp>
#include <opencv2/flann/lsh_table.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include "require.h"

namespace bimslam::slam {
namespace {

constexpr int kDescriptorBytes = static_cast<int>(sizeof(Descriptor));
static_assert(kDescriptorBytes == 32, "ORB descriptors are 256 bits");
using LshTable = cvflann::lsh::LshTable<unsigned char>;
using Row = cvflann::lsh::FeatureIndex;
constexpr int kDead = -1;

// The keys probed around a descriptor's own: those differing in up to `level` of `bits` bits.
std::vector<cvflann::lsh::BucketKey> ProbeMasks(int bits, int level) {
  std::vector<cvflann::lsh::BucketKey> masks{0};
  if (level >= 1) {
    for (int a = 0; a < bits; ++a) masks.push_back(1u << a);
  }
  if (level >= 2) {
    for (int a = 0; a < bits; ++a) {
      for (int b = a + 1; b < bits; ++b) masks.push_back((1u << a) | (1u << b));
    }
  }
  return masks;
}

// Sets OpenCV's per-thread generator, which FLANN's LSH tables draw their bit samples from,
// for the lifetime of this object, and restores it afterwards, so that building the tables is
// deterministic and leaves the caller's OpenCV random stream as it was.
class SeededOpenCvRng {
 public:
  explicit SeededOpenCvRng(std::uint64_t seed) : saved_(cv::theRNG().state) {
    cv::theRNG().state = seed == 0 ? 0x9e3779b97f4a7c15ULL : seed;
  }
  ~SeededOpenCvRng() { cv::theRNG().state = saved_; }
  SeededOpenCvRng(const SeededOpenCvRng&) = delete;
  SeededOpenCvRng& operator=(const SeededOpenCvRng&) = delete;

 private:
  std::uint64_t saved_;
};

std::uint64_t Mix(std::uint64_t a, std::uint64_t b) {
  // splitmix64's finaliser over the pair
  std::uint64_t z = a + 0x9e3779b97f4a7c15ULL * (b + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Moves the rows within max_hamming of d to the front of *rows, in order; returns how many.
// The Hamming distances are a large part of a query: on x86-64 a clone compiled for the
// POPCNT instruction is picked at load time where the CPU has it (without it gcc calls
// libgcc's __popcountdi2 once per word, which made the whole query 1.7 times slower).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("popcnt", "default")))
#endif
size_t
KeepWithin(const Descriptor& d, const Descriptor* data, int max_hamming, std::vector<Row>* rows) {
  size_t kept = 0;
  for (const Row row : *rows) {
    const Descriptor& x = data[row];
    const int distance = __builtin_popcountll(d[0] ^ x[0]) + __builtin_popcountll(d[1] ^ x[1]) +
                         __builtin_popcountll(d[2] ^ x[2]) + __builtin_popcountll(d[3] ^ x[3]);
    if (distance <= max_hamming) (*rows)[kept++] = row;
  }
  return kept;
}

// The k-th of `used` indices spread evenly over [0, n) (all of them when used == n).
int EvenlySpread(int k, int n, int used) { return static_cast<int>(static_cast<std::int64_t>(k) * n / used); }

}  // namespace

std::vector<std::string> KeyFrameDatabaseOptions::Validate() const {
  std::vector<std::string> p;
  Require(max_descriptors_per_keyframe >= 1, "max_descriptors_per_keyframe", ">= 1", max_descriptors_per_keyframe, &p);
  Require(max_query_descriptors >= 1, "max_query_descriptors", ">= 1", max_query_descriptors, &p);
  Require(max_hamming >= 0 && max_hamming <= 256, "max_hamming", "in [0, 256]", max_hamming, &p);
  Require(lsh_tables >= 1 && lsh_tables <= 64, "lsh_tables", "in [1, 64]", lsh_tables, &p);
  Require(lsh_multi_probe_level >= 0 && lsh_multi_probe_level <= 2, "lsh_multi_probe_level", "in [0, 2]",
          lsh_multi_probe_level, &p);
  Require(extra_key_bits >= -4 && extra_key_bits <= 8, "extra_key_bits", "in [-4, 8]", extra_key_bits, &p);
  // FLANN may keep an array or a bitset of 2^bits keys per table.
  Require(min_key_bits >= 1 && min_key_bits <= 28, "min_key_bits", "in [1, 28]", min_key_bits, &p);
  Require(max_key_bits >= min_key_bits && max_key_bits <= 28, "max_key_bits", "in [min_key_bits, 28]", max_key_bits,
          &p);
  Require(max_bucket_rows >= 1, "max_bucket_rows", ">= 1", max_bucket_rows, &p);
  return p;
}

struct KeyFrameDatabase::Impl {
  struct Slot {
    KeyFrameId keyframe = kNoId;
    int map = 0;
    bool live = true;
    size_t first_row = 0, rows = 0;  // its descriptors, consecutive
  };

  KeyFrameDatabaseOptions options;
  std::map<KeyFrameId, int> slot_of;  // live keyframes -> slot
  std::vector<Slot> slots;            // every keyframe since the last rebuild
  std::vector<Descriptor> data;       // one descriptor per row
  std::vector<int> owner;             // row -> slot, kDead once its keyframe is removed
  int dead_rows = 0;
  std::vector<LshTable> tables;
  std::vector<cvflann::lsh::BucketKey> probes;
  int key_bits = 0;
  int rebuilds = 0;

  int KeyBitsFor(size_t rows) const {
    const int bits = static_cast<int>(std::ceil(std::log2(std::max<double>(2.0, static_cast<double>(rows)))));
    return std::clamp(bits + options.extra_key_bits, options.min_key_bits, options.max_key_bits);
  }

  // Drops the removed rows and slots and hashes everything again with keys sized for the rows.
  void Rebuild() {
    std::vector<Slot> kept_slots;
    std::vector<Descriptor> kept_data;
    std::vector<int> kept_owner;
    kept_data.reserve(LiveRows());
    kept_owner.reserve(LiveRows());
    for (const Slot& slot : slots) {
      if (!slot.live) continue;
      Slot moved = slot;
      moved.first_row = kept_data.size();
      kept_data.insert(kept_data.end(), data.begin() + static_cast<std::ptrdiff_t>(slot.first_row),
                       data.begin() + static_cast<std::ptrdiff_t>(slot.first_row + slot.rows));
      kept_owner.insert(kept_owner.end(), slot.rows, static_cast<int>(kept_slots.size()));
      kept_slots.push_back(moved);
    }
    slots = std::move(kept_slots);
    data = std::move(kept_data);
    owner = std::move(kept_owner);
    dead_rows = 0;
    slot_of.clear();
    for (size_t s = 0; s < slots.size(); ++s) slot_of[slots[s].keyframe] = static_cast<int>(s);

    key_bits = KeyBitsFor(data.size());
    tables.clear();
    tables.reserve(options.lsh_tables);
    const SeededOpenCvRng seeded(Mix(options.seed, static_cast<std::uint64_t>(rebuilds)));
    const cvflann::Matrix<unsigned char> rows(reinterpret_cast<unsigned char*>(data.data()), data.size(),
                                              kDescriptorBytes);
    for (int t = 0; t < options.lsh_tables; ++t) {
      tables.emplace_back(kDescriptorBytes, key_bits);  // draws its bit sample
      if (!data.empty()) tables.back().add(rows);
    }
    probes = ProbeMasks(key_bits, options.lsh_multi_probe_level);
    ++rebuilds;
  }

  size_t LiveRows() const { return data.size() - static_cast<size_t>(dead_rows); }
};

KeyFrameDatabase::KeyFrameDatabase(const KeyFrameDatabaseOptions& options) : impl_(std::make_unique<Impl>()) {
  if (const auto problems = options.Validate(); !problems.empty()) {
    std::string all;
    for (const auto& p : problems) all += (all.empty() ? "" : "; ") + p;
    throw std::invalid_argument("keyframe database options: " + all);
  }
  impl_->options = options;
}

KeyFrameDatabase::~KeyFrameDatabase() = default;
KeyFrameDatabase::KeyFrameDatabase(KeyFrameDatabase&&) noexcept = default;
KeyFrameDatabase& KeyFrameDatabase::operator=(KeyFrameDatabase&&) noexcept = default;

void KeyFrameDatabase::Add(KeyFrameId keyframe, int map, const std::vector<Descriptor>& descriptors) {
  Impl& m = *impl_;
  if (m.slot_of.count(keyframe)) {
    throw std::invalid_argument("keyframe database: keyframe " + std::to_string(keyframe) + " is already stored");
  }
  const int slot = static_cast<int>(m.slots.size());
  const int given = static_cast<int>(descriptors.size());
  const int n = std::min(given, m.options.max_descriptors_per_keyframe);
  const size_t first = m.data.size();
  m.slots.push_back({keyframe, map, true, first, static_cast<size_t>(n)});
  m.slot_of[keyframe] = slot;
  for (int k = 0; k < n; ++k) {
    m.data.push_back(descriptors[EvenlySpread(k, given, n)]);
    m.owner.push_back(slot);
  }
  // Rebuilt each time the rows pass a power of two (their key then grows by a bit), else
  // hashed in.
  if (m.tables.empty() || m.KeyBitsFor(m.data.size()) > m.key_bits) {
    m.Rebuild();
    return;
  }
  for (LshTable& table : m.tables) {
    for (size_t row = first; row < m.data.size(); ++row) {
      table.add(static_cast<unsigned int>(row), reinterpret_cast<const unsigned char*>(m.data[row].data()));
    }
  }
}

void KeyFrameDatabase::Remove(KeyFrameId keyframe) {
  Impl& m = *impl_;
  const auto it = m.slot_of.find(keyframe);
  if (it == m.slot_of.end()) return;
  const int slot = it->second;
  m.slot_of.erase(it);
  Impl::Slot& s = m.slots[slot];
  s.live = false;
  for (size_t row = s.first_row; row < s.first_row + s.rows; ++row) m.owner[row] = kDead;
  m.dead_rows += static_cast<int>(s.rows);
  // Mostly dead: queries would pay for the removed rows.
  if (static_cast<size_t>(m.dead_rows) > m.LiveRows()) m.Rebuild();
}

void KeyFrameDatabase::Retain(const std::function<bool(KeyFrameId)>& keep) {
  // Collected first: a removal may rebuild the index and its slot table.
  std::vector<KeyFrameId> gone;
  for (const auto& [keyframe, slot] : impl_->slot_of) {
    if (!keep(keyframe)) gone.push_back(keyframe);
  }
  for (KeyFrameId keyframe : gone) Remove(keyframe);
}

bool KeyFrameDatabase::Contains(KeyFrameId keyframe) const { return impl_->slot_of.count(keyframe) > 0; }
int KeyFrameDatabase::size() const { return static_cast<int>(impl_->slot_of.size()); }
int KeyFrameDatabase::rebuilds() const { return impl_->rebuilds; }
int KeyFrameDatabase::key_bits() const { return impl_->key_bits; }

std::vector<PlaceCandidate> KeyFrameDatabase::Query(const std::vector<Descriptor>& descriptors, const PlaceQuery& query,
                                                    QueryStats* stats) const {
  const Impl& m = *impl_;
  std::vector<PlaceCandidate> out;
  if (descriptors.empty() || m.slot_of.empty() || query.max_candidates <= 0) return out;
  const int n = static_cast<int>(descriptors.size());
  const int used = std::min(n, m.options.max_query_descriptors);
  const double live = static_cast<double>(m.slot_of.size());

  // Per slot: whether the query may return it, and its tally.
  std::vector<char> allowed(m.slots.size(), 0);
  for (size_t s = 0; s < m.slots.size(); ++s) {
    const Impl::Slot& slot = m.slots[s];
    allowed[s] = slot.live && !query.excluded.count(slot.keyframe) && (!query.map || slot.map == *query.map);
  }
  std::vector<int> votes(m.slots.size(), 0), last_voter(m.slots.size(), -1);
  std::vector<double> score(m.slots.size(), 0.0);

  std::vector<Row> rows;
  std::vector<int> matched;
  std::int64_t examined = 0, skipped = 0, within = 0;
  for (int k = 0; k < used; ++k) {
    const Descriptor& d = descriptors[EvenlySpread(k, n, used)];
    const auto* bytes = reinterpret_cast<const unsigned char*>(d.data());
    rows.clear();
    for (const LshTable& table : m.tables) {
      const auto key = static_cast<cvflann::lsh::BucketKey>(table.getKey(bytes));
      for (const cvflann::lsh::BucketKey mask : m.probes) {
        const cvflann::lsh::Bucket* bucket = table.getBucketFromKey(key ^ mask);
        if (!bucket || bucket->empty()) continue;
        if (static_cast<int>(bucket->size()) > m.options.max_bucket_rows) {
          ++skipped;
          continue;
        }
        rows.insert(rows.end(), bucket->begin(), bucket->end());
      }
    }
    // Each row once (a match often shares the query's bucket in several tables), and in memory
    // order, so that the rows stream from memory instead of jumping about.
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
    examined += static_cast<std::int64_t>(rows.size());
    const size_t kept = KeepWithin(d, m.data.data(), m.options.max_hamming, &rows);
    within += static_cast<std::int64_t>(kept);
    matched.clear();
    for (size_t r = 0; r < kept; ++r) {
      const int slot = m.owner[rows[r]];
      if (slot == kDead || last_voter[slot] == k) continue;
      last_voter[slot] = k;
      matched.push_back(slot);
    }
    if (matched.empty()) continue;
    // Rarity over the whole database, before the query's restrictions.
    const double weight = std::log((live + 1.0) / static_cast<double>(matched.size()));
    for (const int slot : matched) {
      if (!allowed[slot]) continue;
      ++votes[slot];
      score[slot] += weight;
    }
  }
  for (size_t s = 0; s < m.slots.size(); ++s) {
    if (votes[s] > 0 && votes[s] >= query.min_votes) {
      out.push_back({m.slots[s].keyframe, m.slots[s].map, votes[s], score[s]});
    }
  }
  std::sort(out.begin(), out.end(), [](const PlaceCandidate& a, const PlaceCandidate& b) {
    return a.score != b.score ? a.score > b.score : a.keyframe < b.keyframe;
  });
  if (static_cast<int>(out.size()) > query.max_candidates) out.resize(query.max_candidates);
  if (stats) {
    stats->descriptors = used;
    stats->rows_examined = examined;
    stats->rows_within = within;
    stats->buckets_skipped = skipped;
  }
  return out;
}

}  // namespace bimslam::slam
