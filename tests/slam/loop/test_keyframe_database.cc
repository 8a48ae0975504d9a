// The keyframe database on synthetic descriptors: a revisit (most of the query's descriptors,
// within ORB's matching distance) ranks first, a look-alike (a part of them, among others)
// below it; restrictions (excluded keyframes, one map) hold; removal and determinism.
#include "loop/keyframe_database.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace bimslam::slam {
namespace {

Descriptor RandomDescriptor(std::mt19937_64& rng) { return {rng(), rng(), rng(), rng()}; }

std::vector<Descriptor> RandomDescriptors(int n, std::mt19937_64& rng) {
  std::vector<Descriptor> d(n);
  for (auto& x : d) x = RandomDescriptor(rng);
  return d;
}

// The same feature seen again: `bits` distinct bits flipped.
Descriptor Perturb(Descriptor d, int bits, std::mt19937_64& rng) {
  Descriptor flipped{};
  for (int k = 0; k < bits;) {
    const std::uint64_t bit = rng() % 256;
    std::uint64_t& word = flipped[bit / 64];
    const std::uint64_t mask = std::uint64_t{1} << (bit % 64);
    if (word & mask) continue;
    word |= mask;
    ++k;
  }
  for (int w = 0; w < 4; ++w) d[w] ^= flipped[w];
  return d;
}

// `share` of `place`'s descriptors (re-observed, 20 bits off), the rest new ones, shuffled:
// what a keyframe of that place (share high) or of a look-alike (share lower) holds.
std::vector<Descriptor> Seeing(const std::vector<Descriptor>& place, double share, std::mt19937_64& rng) {
  std::vector<Descriptor> out;
  const int shared = static_cast<int>(share * place.size());
  for (int i = 0; i < static_cast<int>(place.size()); ++i) {
    out.push_back(i < shared ? Perturb(place[i], 20, rng) : RandomDescriptor(rng));
  }
  std::shuffle(out.begin(), out.end(), rng);
  return out;
}

constexpr int kFeatures = 300;
constexpr KeyFrameId kDistractors = 150;
constexpr KeyFrameId kRevisit = 1000, kLookAlike = 1001, kOtherMapRevisit = 1002;

struct Scene {
  KeyFrameDatabase db;
  std::vector<Descriptor> query;
  std::set<KeyFrameId> covisible;  // the query's neighbours in the current map (map 1)
};

// 150 distractor keyframes of other places (map 0), the revisit (70 % of the place, map 0),
// the look-alike (35 %, map 0), a revisit in the current map (50 %, map 1), and four
// keyframes covisible with the query (its own descriptors 4 bits off, map 1).
Scene MakeScene(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Scene s;
  const std::vector<Descriptor> place = RandomDescriptors(kFeatures, rng);
  for (KeyFrameId id = 0; id < kDistractors; ++id) s.db.Add(id, 0, RandomDescriptors(kFeatures, rng));
  s.db.Add(kRevisit, 0, Seeing(place, 0.7, rng));
  s.db.Add(kLookAlike, 0, Seeing(place, 0.35, rng));
  s.db.Add(kOtherMapRevisit, 1, Seeing(place, 0.5, rng));
  s.query = Seeing(place, 1.0, rng);
  for (KeyFrameId id = 2000; id < 2004; ++id) {
    // The keyframes just before the query: its own features, a few bits apart.
    std::vector<Descriptor> neighbour;
    for (const Descriptor& d : s.query) neighbour.push_back(Perturb(d, 4, rng));
    s.db.Add(id, 1, neighbour);
    s.covisible.insert(id);
  }
  return s;
}

int RankOf(const std::vector<PlaceCandidate>& c, KeyFrameId id) {
  for (size_t i = 0; i < c.size(); ++i) {
    if (c[i].keyframe == id) return static_cast<int>(i);
  }
  return -1;
}

TEST(KeyFrameDatabase, RanksTheRevisitAboveTheLookAlike) {
  const Scene s = MakeScene(7);
  PlaceQuery q;
  q.excluded = s.covisible;
  q.map = 0;
  const std::vector<PlaceCandidate> c = s.db.Query(s.query, q);
  ASSERT_GE(c.size(), 2u);
  EXPECT_EQ(c[0].keyframe, kRevisit);
  ASSERT_EQ(RankOf(c, kLookAlike), 1);
  EXPECT_LT(c[1].score, c[0].score);
  // What LSH finds: a shared descriptor is up to h = 40 bits from the query's (20 flipped on
  // each side), so it shares the query's key of K bits in one table with probability at least
  // (1 - h/256)^K, in one of L tables with P = 1 - (1 - that)^L. 70 % of the query
  // descriptors used have one in the revisit, 35 % in the look-alike; a distractor shares
  // nothing (two random descriptors lie within 50 bits with probability ~1e-23).
  const KeyFrameDatabaseOptions o;
  const int used = std::min(kFeatures, o.max_query_descriptors);
  const double P = 1.0 - std::pow(1.0 - std::pow(1.0 - 40.0 / 256.0, s.db.key_bits()), o.lsh_tables);
  EXPECT_GE(c[0].votes, 0.7 * 0.7 * used * P);  // 0.7: binomial scatter, > 3 sigma
  EXPECT_LE(c[1].votes, 0.35 * used + 1);
  if (c.size() > 2) {
    EXPECT_LE(c[2].votes, 2);
  }
}

TEST(KeyFrameDatabase, HonoursExclusionsAndMaps) {
  const Scene s = MakeScene(8);
  PlaceQuery any_map;
  any_map.max_candidates = 20;
  // Unrestricted, the covisible keyframes come first (8 bits from the query: LSH finds nearly
  // all of their descriptors, against ~a quarter of the revisit's, 40 bits off).
  std::vector<PlaceCandidate> c = s.db.Query(s.query, any_map);
  ASSERT_GE(c.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(s.covisible.count(c[i].keyframe)) << i;

  PlaceQuery loop = any_map;  // loop detection: the current map, less the neighbours
  loop.map = 1;
  loop.excluded = s.covisible;
  c = s.db.Query(s.query, loop);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].keyframe, kOtherMapRevisit);
  for (const PlaceCandidate& p : c) {
    EXPECT_EQ(p.map, 1);
    EXPECT_FALSE(s.covisible.count(p.keyframe));
  }

  PlaceQuery everywhere = any_map;  // relocalisation: every map, less the neighbours
  everywhere.excluded = s.covisible;
  c = s.db.Query(s.query, everywhere);
  ASSERT_GE(c.size(), 3u);
  EXPECT_EQ(c[0].keyframe, kRevisit);
  EXPECT_EQ(c[1].keyframe, kOtherMapRevisit);
  EXPECT_EQ(c[2].keyframe, kLookAlike);
}

TEST(KeyFrameDatabase, ForgetsRemovedKeyFrames) {
  Scene s = MakeScene(9);
  PlaceQuery q;
  q.excluded = s.covisible;
  q.map = 0;
  s.db.Remove(kRevisit);
  EXPECT_FALSE(s.db.Contains(kRevisit));
  // Removing most keyframes rebuilds the tables; what is left is still found.
  const int rebuilds = s.db.rebuilds();
  for (KeyFrameId id = 0; id < kDistractors; id += 3) s.db.Remove(id);
  for (KeyFrameId id = 1; id < kDistractors; id += 3) s.db.Remove(id);
  EXPECT_EQ(s.db.size(), kDistractors / 3 + 1 + 1 + 4);
  EXPECT_GT(s.db.rebuilds(), rebuilds);
  const std::vector<PlaceCandidate> c = s.db.Query(s.query, q);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].keyframe, kLookAlike);
  EXPECT_EQ(RankOf(c, kRevisit), -1);
  EXPECT_THROW(s.db.Add(kLookAlike, 0, s.query), std::invalid_argument);
}

// Kept in step with a map: every keyframe the predicate refuses goes, the rest stay, and a
// removal that rebuilds the tables part-way does not upset the others.
TEST(KeyFrameDatabase, RetainsWhatThePredicateKeeps) {
  Scene s = MakeScene(9);
  const int size = s.db.size(), rebuilds = s.db.rebuilds();
  s.db.Retain([](KeyFrameId id) { return id >= kDistractors || id % 3 == 2; });
  EXPECT_EQ(s.db.size(), size - static_cast<int>(kDistractors - kDistractors / 3));
  EXPECT_GT(s.db.rebuilds(), rebuilds);
  for (KeyFrameId id = 0; id < kDistractors; ++id) EXPECT_EQ(s.db.Contains(id), id % 3 == 2) << id;
  EXPECT_TRUE(s.db.Contains(kRevisit));
  PlaceQuery q;
  q.excluded = s.covisible;
  q.map = 0;
  const std::vector<PlaceCandidate> c = s.db.Query(s.query, q);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].keyframe, kRevisit);
}

TEST(KeyFrameDatabase, GrowsItsKeysWithTheDescriptors) {
  KeyFrameDatabase db;
  std::mt19937_64 rng(3);
  const KeyFrameDatabaseOptions o;
  // 100 descriptors per keyframe: 12,800 after 128 keyframes, keys of ceil(log2) + extra bits
  // (at least min_key_bits = 10), rebuilt at the first keyframe and then once per power of two
  // passed where that lengthens the key: 256 (to 11 bits), 512, ..., 8192 (16 bits).
  ASSERT_EQ(o.extra_key_bits, 2);
  ASSERT_EQ(o.min_key_bits, 10);
  for (KeyFrameId id = 0; id < 128; ++id) db.Add(id, 0, RandomDescriptors(100, rng));
  EXPECT_EQ(db.key_bits(), 14 + o.extra_key_bits);
  EXPECT_EQ(db.rebuilds(), 1 + 6);
  // A rebuild keeps what is stored: the first keyframe is still found.
  std::mt19937_64 again(3);
  const std::vector<Descriptor> first = RandomDescriptors(100, again);
  const std::vector<PlaceCandidate> c = db.Query(first, PlaceQuery{});
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].keyframe, 0);
  EXPECT_EQ(c[0].votes, std::min(100, o.max_query_descriptors));
}

TEST(KeyFrameDatabase, SameInputsGiveTheSameCandidates) {
  const Scene a = MakeScene(11);
  const Scene b = MakeScene(11);
  PlaceQuery q;
  q.max_candidates = 50;
  const std::vector<PlaceCandidate> ca = a.db.Query(a.query, q), cb = b.db.Query(b.query, q);
  ASSERT_EQ(ca.size(), cb.size());
  for (size_t i = 0; i < ca.size(); ++i) {
    EXPECT_EQ(ca[i].keyframe, cb[i].keyframe);
    EXPECT_EQ(ca[i].votes, cb[i].votes);
    EXPECT_EQ(ca[i].score, cb[i].score);
  }
}

TEST(KeyFrameDatabase, RefusesBadOptions) {
  KeyFrameDatabaseOptions o;
  o.max_hamming = 300;
  o.max_key_bits = 5;
  EXPECT_EQ(o.Validate().size(), 2u);
  EXPECT_THROW(KeyFrameDatabase{o}, std::invalid_argument);
}

}  // namespace
}  // namespace bimslam::slam
