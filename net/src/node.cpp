#include "ratslam/net/node.hpp"

#include <algorithm>
#include <bit>

namespace ratslam::net {

namespace {

std::size_t max_delta_body(std::uint32_t cells, std::size_t compress_bound) {
    // Template fields (26 bytes) + length + zstd frame; other kinds are < 128 bytes.
    return std::max<std::size_t>(128, 30 + std::max<std::size_t>(compress_bound, cells));
}

}  // namespace

Node::Node(const NodeConfig& config, const Key& key)
    : config_(config),
      key_(key),
      codec_(config.template_cells, config.max_template_cells, config.zstd_level),
      reassembler_([&] {
          ReassemblyConfig r = config.reassembly;
          // A whole template or summary must fit a slot.
          const std::size_t need =
              std::max(max_delta_body(config.template_cells, codec_.compress_bound()), 2 + kMaxSummaryOrigins * 18);
          r.max_message = std::max(r.max_message, need);
          r.max_message = std::min<std::size_t>(r.max_message, std::size_t{kMaxFragments} * kMaxChunk);
          return r;
      }()) {
    config_.max_origins = std::clamp<std::size_t>(config_.max_origins, 1, kMaxSummaryOrigins);
    config_.max_peers = std::max<std::size_t>(config_.max_peers, 1);
    if (config_.pull_windows == 0) config_.pull_windows = 1;
    origins_.resize(config_.max_origins);
    for (Origin& o : origins_) {
        o.templates.resize(config_.capacity[0]);
        o.pixels.resize(std::size_t{config_.capacity[0]} * config_.template_cells);
        o.experiences.resize(config_.capacity[1]);
        o.links.resize(config_.capacity[2]);
        o.merges.resize(config_.capacity[3]);
        for (int k = 0; k < kKinds; ++k) o.kinds[k].held.assign(config_.capacity[k], 0);
    }
    origins_[0].used = true;
    origins_[0].id = config_.robot;
    peers_.resize(config_.max_peers);
    const std::size_t body = max_delta_body(config_.template_cells, codec_.compress_bound());
    tx_body_.resize(std::max<std::size_t>(body, 2 + kMaxSummaryOrigins * 18));
    tx_datagram_.resize(kMaxDatagram);
    rx_plain_.resize(kMaxDatagram);
    rx_pixels_.resize(config_.template_cells);
    scratch_.resize(config_.template_cells + 256);
    tokens_ = config_.burst_bytes;
}

// ---- store --------------------------------------------------------------

Node::Origin* Node::find_origin(std::uint16_t id) {
    for (Origin& o : origins_)
        if (o.used && o.id == id) return &o;
    return nullptr;
}

const Node::Origin* Node::find_origin(std::uint16_t id) const {
    for (const Origin& o : origins_)
        if (o.used && o.id == id) return &o;
    return nullptr;
}

Node::Origin* Node::origin_for(std::uint16_t id) {
    if (Origin* o = find_origin(id)) return o;
    for (Origin& o : origins_) {
        if (!o.used) {
            o.used = true;
            o.id = id;
            return &o;
        }
    }
    return nullptr;
}

bool Node::held(const Origin& o, DeltaKind k, std::uint32_t seq) const {
    const KindStore& ks = o.kinds[kind_index(k)];
    return seq < ks.held.size() && ks.held[seq] != 0;
}

Delta Node::get(const Origin& o, DeltaKind k, std::uint32_t seq) const {
    Delta d;
    d.kind = k;
    switch (k) {
        case DeltaKind::Template:
            d.templ = o.templates[seq];
            d.templ.pixels = o.pixels.data() + std::size_t{seq} * config_.template_cells;
            break;
        case DeltaKind::Experience: d.experience = o.experiences[seq]; break;
        case DeltaKind::Link: d.link = o.links[seq]; break;
        case DeltaKind::Merge: d.merge = o.merges[seq]; break;
    }
    return d;
}

Error Node::store(Origin& o, const Delta& d) {
    const int k = kind_index(d.kind);
    KindStore& ks = o.kinds[k];
    const std::uint32_t seq = d.id().seq;
    if (seq >= ks.held.size()) return Error::StoreFull;
    if (ks.held[seq] != 0) {
        ++counters_.duplicates;
        return Error::Ok;
    }
    switch (d.kind) {
        case DeltaKind::Template: {
            if (d.templ.cells != config_.template_cells || d.templ.pixels == nullptr) return Error::Malformed;
            std::uint8_t* px = o.pixels.data() + std::size_t{seq} * config_.template_cells;
            std::copy(d.templ.pixels, d.templ.pixels + config_.template_cells, px);
            o.templates[seq] = d.templ;
            o.templates[seq].pixels = nullptr;  // get() points into the pool
            break;
        }
        case DeltaKind::Experience: o.experiences[seq] = d.experience; break;
        case DeltaKind::Link: o.links[seq] = d.link; break;
        case DeltaKind::Merge: o.merges[seq] = d.merge; break;
    }
    ks.held[seq] = 1;
    ++ks.count;
    while (ks.high_water < ks.held.size() && ks.held[ks.high_water] != 0) ++ks.high_water;
    ++counters_.applied;
    return Error::Ok;
}

Error Node::offer(const Delta& d) {
    if (d.kind < DeltaKind::Template || d.kind > DeltaKind::Merge) return Error::BadType;
    const GlobalId id = d.id();
    if (id.robot != config_.robot) return Error::Malformed;
    Origin& self = origins_[0];
    const KindStore& ks = self.kinds[kind_index(d.kind)];
    if (id.seq < ks.high_water) return Error::Ok;  // already offered
    if (id.seq != ks.high_water) return Error::Malformed;
    return store(self, d);
}

std::uint32_t Node::high_water(std::uint16_t origin, DeltaKind kind) const {
    const Origin* o = find_origin(origin);
    return o == nullptr ? 0 : o->kinds[kind_index(kind)].high_water;
}

void Node::summary(Summary& out) const {
    out.count = 0;
    // Origins in increasing id order (canonical); max_origins is small.
    std::int32_t last = -1;
    for (;;) {
        const Origin* next = nullptr;
        for (const Origin& o : origins_)
            if (o.used && static_cast<std::int32_t>(o.id) > last && (next == nullptr || o.id < next->id)) next = &o;
        if (next == nullptr || out.count >= kMaxSummaryOrigins) break;
        SummaryEntry& e = out.entries[out.count++];
        e.origin = next->id;
        for (int k = 0; k < kKinds; ++k) e.high_water[k] = next->kinds[k].high_water;
        last = next->id;
    }
}

std::uint64_t Node::digest() const {
    std::uint64_t h = 14695981039346656037ull;
    auto mix = [&h](const std::uint8_t* p, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) {
            h ^= p[i];
            h *= 1099511628211ull;
        }
    };
    Summary s;
    summary(s);
    for (std::uint16_t i = 0; i < s.count; ++i) {
        const Origin& o = *find_origin(s.entries[i].origin);
        for (int k = 0; k < kKinds; ++k) {
            const DeltaKind kind = static_cast<DeltaKind>(k + 1);
            for (std::uint32_t seq = 0; seq < o.kinds[k].held.size(); ++seq) {
                if (o.kinds[k].held[seq] == 0) continue;
                const std::size_t n = encode_delta_canonical(get(o, kind, seq), scratch_);
                mix(scratch_.data(), n);
            }
        }
    }
    return h;
}

std::size_t Node::held_total() const {
    std::size_t n = 0;
    for (const Origin& o : origins_)
        if (o.used)
            for (const KindStore& ks : o.kinds) n += ks.count;
    return n;
}

std::size_t Node::peers() const {
    std::size_t n = 0;
    for (const Peer& p : peers_) n += p.used ? 1 : 0;
    return n;
}

std::size_t Node::memory_bytes() const {
    std::size_t n = sizeof(*this) + reassembler_.memory_bytes();
    for (const Origin& o : origins_) {
        n += o.templates.capacity() * sizeof(TemplateDelta) + o.pixels.capacity() +
             o.experiences.capacity() * sizeof(ExperienceDelta) + o.links.capacity() * sizeof(LinkDelta) +
             o.merges.capacity() * sizeof(MergeDelta);
        for (const KindStore& ks : o.kinds) n += ks.held.capacity();
    }
    n += origins_.capacity() * sizeof(Origin) + peers_.capacity() * sizeof(Peer);
    n += rx_plain_.capacity() + rx_pixels_.capacity() + tx_body_.capacity() + tx_datagram_.capacity() +
         scratch_.capacity();
    return n;
}

// ---- receiving ----------------------------------------------------------

Node::Peer* Node::peer_for(std::uint16_t robot, std::int64_t now) {
    Peer* free_slot = nullptr;
    Peer* stale = nullptr;
    for (Peer& p : peers_) {
        if (p.used && p.robot == robot) return &p;
        if (!p.used) {
            if (free_slot == nullptr) free_slot = &p;
        } else if (now - p.last_seen > config_.peer_timeout_ms &&
                   (stale == nullptr || p.last_seen < stale->last_seen)) {
            stale = &p;
        }
    }
    Peer* p = free_slot != nullptr ? free_slot : stale;
    if (p == nullptr) return nullptr;
    *p = Peer{};
    p->used = true;
    p->robot = robot;
    return p;
}

void Node::note_other_structure(std::uint16_t sender) {
    auto& seen = counters_.other_structure_senders;
    const auto end = seen.begin() + static_cast<std::ptrdiff_t>(counters_.other_structure_count);
    if (std::find(seen.begin(), end, sender) == end && counters_.other_structure_count < seen.size())
        seen[counters_.other_structure_count++] = sender;
}

void Node::receive(std::span<const std::uint8_t> datagram, const Endpoint& from, std::int64_t now) {
    ++counters_.datagrams_in;
    counters_.bytes_in += datagram.size();
    Header h;
    const Error he = decode_header(datagram, h);
    if (he != Error::Ok) return drop(he);
    if (h.sender == config_.robot) {
        ++counters_.own_ignored;
        return;
    }
    // The tag first: nothing below runs on unauthenticated bytes.
    std::size_t plain_len = 0;
    const Error ae = open(key_, h, datagram, rx_plain_.data(), plain_len);
    if (ae != Error::Ok) return drop(ae);
    // A robot of the fleet (it has the key) configured with another geometry:
    // its templates and pose-cell places mean nothing here. It takes no slot.
    if (h.structure != config_.structure) {
        note_other_structure(h.sender);
        return drop(Error::OtherStructure);
    }
    Peer* peer = peer_for(h.sender, now);
    if (peer == nullptr) return drop(Error::PeerSlotsFull);
    // Replay window per (sender, session). A restart brings a new session; the
    // previous one's window is kept so its late packets still are checked.
    // (A session older than that is not remembered: its replayed packets would
    // open a new window, but they carry deltas already held, which change nothing.)
    bool fresh = false;
    if (peer->session == h.session && peer->last_seen != 0) {
        fresh = peer->window.accept(h.counter);
    } else if (peer->has_prev && peer->prev_session == h.session) {
        fresh = peer->prev_window.accept(h.counter);
    } else {
        if (peer->last_seen != 0 || peer->session != 0) {
            peer->prev_session = peer->session;
            peer->prev_window = peer->window;
            peer->has_prev = true;
        }
        peer->session = h.session;
        peer->window.reset();
        fresh = peer->window.accept(h.counter);
    }
    if (!fresh) return drop(Error::Replay);
    peer->endpoint = from;
    peer->last_seen = now == 0 ? 1 : now;
    const std::span<const std::uint8_t> plain(rx_plain_.data(), plain_len);
    if (h.frag_count == 1) return handle(h.type, plain, *peer, now);
    const Reassembler::Result r =
        reassembler_.add(h.sender, h.session, h.msg_id, h.type, h.frag_index, h.frag_count, plain, now);
    if (r.error != Error::Ok) return drop(r.error);
    if (r.complete) handle(h.type, r.message, *peer, now);
}

void Node::handle(MsgType type, std::span<const std::uint8_t> body, Peer& peer, std::int64_t now) {
    switch (type) {
        case MsgType::Template:
        case MsgType::Experience:
        case MsgType::Link:
        case MsgType::Merge: {
            Delta d;
            const Error e = decode_delta(type, body, codec_, rx_pixels_.data(), d);
            if (e != Error::Ok) return drop(e);
            const std::uint16_t origin = d.id().robot;
            if (origin == config_.robot) {
                ++counters_.duplicates;  // we are the authority on our own deltas
                return;
            }
            Origin* o = origin_for(origin);
            if (o == nullptr) return drop(Error::StoreFull);
            const Error se = store(*o, d);
            if (se != Error::Ok) return drop(se);
            // From its origin, a delta beyond a hole: the origin holds what is
            // missing, ask it now rather than at its next summary.
            if (origin == peer.robot) pull_holes(*o, kind_index(d.kind), d.id().seq, peer, now);
            return;
        }
        case MsgType::Summary: {
            const Error e = decode_summary(body, rx_summary_);
            if (e != Error::Ok) return drop(e);
            on_summary(rx_summary_, peer, now);
            return;
        }
        case MsgType::Pull: {
            Pull p;
            const Error e = decode_pull(body, p);
            if (e != Error::Ok) return drop(e);
            ++counters_.pulls_received;
            Task t{p.origin, p.kind, p.first, p.want};
            // The same window again replaces the pending one; a full queue
            // drops the oldest (the peer pulls again if it still lacks it).
            for (int i = 0; i < peer.n_serve; ++i) {
                Task& q = peer.serve[i];
                if (q.origin == t.origin && q.kind == t.kind && q.first == t.first) {
                    q = t;
                    return;
                }
            }
            if (peer.n_serve == kTasks) {
                for (int i = 1; i < kTasks; ++i) peer.serve[i - 1] = peer.serve[i];
                --peer.n_serve;
            }
            peer.serve[peer.n_serve++] = t;
            return;
        }
    }
}

void Node::pull_holes(Origin& o, int k, std::uint32_t end, Peer& peer, std::int64_t now) {
    KindStore& ks = o.kinds[k];
    if (end <= ks.high_water || peer.n_pulls == kTasks) return;
    if (ks.last_pull >= 0 && now - ks.last_pull < config_.pull_interval_ms) return;
    std::uint64_t want = 0;
    for (std::uint32_t b = 0; b < 64 && ks.high_water + b < end; ++b)
        if (ks.held[ks.high_water + b] == 0) want |= std::uint64_t{1} << b;
    if (want == 0) return;
    peer.pulls[peer.n_pulls++] = Pull{o.id, static_cast<DeltaKind>(k + 1), ks.high_water, want};
    ks.last_pull = now;
}

void Node::on_summary(const Summary& s, Peer& peer, std::int64_t now) {
    for (std::uint16_t i = 0; i < s.count; ++i) {
        const SummaryEntry& e = s.entries[i];
        if (e.origin == config_.robot) continue;
        Origin* o = find_origin(e.origin);
        for (int k = 0; k < kKinds; ++k) {
            const std::uint32_t mine = o == nullptr ? 0 : o->kinds[k].high_water;
            if (e.high_water[k] <= mine || mine >= config_.capacity[k]) continue;
            if (o == nullptr) {
                o = origin_for(e.origin);
                if (o == nullptr) break;  // store full of origins: counted when deltas come
            }
            KindStore& ks = o->kinds[k];
            if (ks.last_pull >= 0 && now - ks.last_pull < config_.pull_interval_ms) continue;
            // One pull per 64-seq window from our high-water mark, naming
            // exactly the seqs we lack (not those held beyond the mark).
            const std::uint32_t end = std::min(e.high_water[k], config_.capacity[k]);
            std::uint32_t first = mine;
            for (std::uint32_t w = 0; w < config_.pull_windows && first < end && peer.n_pulls < kTasks; ++w) {
                std::uint64_t want = 0;
                for (std::uint32_t b = 0; b < 64 && first + b < end; ++b)
                    if (ks.held[first + b] == 0) want |= std::uint64_t{1} << b;
                if (want != 0) {
                    peer.pulls[peer.n_pulls++] = Pull{e.origin, static_cast<DeltaKind>(k + 1), first, want};
                    ks.last_pull = now;
                }
                first += 64;
            }
        }
    }
}

// ---- sending ------------------------------------------------------------

bool Node::send_message(MsgType type, std::uint64_t msg_id, std::span<const std::uint8_t> body, const Endpoint* to,
                        void* ctx, SendFn send) {
    const std::size_t frags = body.empty() ? 1 : (body.size() + kMaxChunk - 1) / kMaxChunk;
    if (frags > kMaxFragments) return false;
    for (std::size_t i = 0; i < frags; ++i) {
        Header h;
        h.type = type;
        h.sender = config_.robot;
        h.session = config_.session;
        h.counter = counter_++;
        h.msg_id = msg_id;
        h.frag_index = static_cast<std::uint16_t>(i);
        h.frag_count = static_cast<std::uint16_t>(frags);
        h.structure = config_.structure;
        const std::size_t b = i * kMaxChunk;
        const std::span<const std::uint8_t> chunk = body.subspan(b, std::min(kMaxChunk, body.size() - b));
        const std::size_t n = seal(key_, h, chunk, tx_datagram_);
        if (n == 0) return false;
        tokens_ -= static_cast<double>(n);
        ++counters_.datagrams_out;
        counters_.bytes_out += n;
        send(ctx, to, std::span<const std::uint8_t>(tx_datagram_.data(), n));
    }
    return true;
}

bool Node::send_delta(const Delta& d, const Endpoint* to, void* ctx, SendFn send) {
    const std::size_t n = encode_delta(d, codec_, tx_body_);
    if (n == 0) return false;
    return send_message(static_cast<MsgType>(d.kind), delta_message_id(d.kind, d.id()),
                        std::span<const std::uint8_t>(tx_body_.data(), n), to, ctx, send);
}

void Node::poll_impl(std::int64_t now, void* ctx, SendFn send) {
    if (!started_) {
        started_ = true;
        last_refill_ = now;
        // The first summary at once; then every interval, at a phase taken
        // from the (random) session id so that robots started together do
        // not all announce, and pull, in the same instant.
        next_announce_ = now;
        announce_phase_ = static_cast<std::int64_t>(config_.session % static_cast<std::uint64_t>(
                                                        std::max<std::int64_t>(config_.announce_interval_ms, 1)));
    }
    if (now > last_refill_) {
        tokens_ = std::min(config_.burst_bytes,
                           tokens_ + config_.rate_bytes_per_s * static_cast<double>(now - last_refill_) / 1000.0);
        last_refill_ = now;
    }
    auto out_of_tokens = [this] {
        if (tokens_ > 0.0) return false;
        ++counters_.rate_limited;
        return true;
    };

    // 1. The summary, every announce interval.
    if (now >= next_announce_ && !out_of_tokens()) {
        next_announce_ = now + config_.announce_interval_ms;
        if (announce_phase_ > 0) {
            next_announce_ = now + announce_phase_;
            announce_phase_ = 0;
        }
        summary(tx_summary_);
        const std::size_t n = encode_summary(tx_summary_, tx_body_);
        if (n > 0 && send_message(MsgType::Summary, msg_id_++, std::span<const std::uint8_t>(tx_body_.data(), n), nullptr, ctx,
                                  send))
            ++counters_.summaries_sent;
    }
    // 2. Our pulls (small, and what lets us catch up).
    for (Peer& p : peers_) {
        if (!p.used) continue;
        while (p.n_pulls > 0 && !out_of_tokens()) {
            const Pull q = p.pulls[0];
            for (int i = 1; i < p.n_pulls; ++i) p.pulls[i - 1] = p.pulls[i];
            --p.n_pulls;
            const std::size_t n = encode_pull(q, tx_body_);
            const Endpoint ep = p.endpoint;
            if (n > 0 && send_message(MsgType::Pull, msg_id_++, std::span<const std::uint8_t>(tx_body_.data(), n), &ep, ctx, send))
                ++counters_.pulls_sent;
        }
    }
    // 3. Our own new deltas, to everyone.
    Origin& self = origins_[0];
    for (int k = 0; k < kKinds; ++k) {
        const DeltaKind kind = static_cast<DeltaKind>(k + 1);
        while (broadcast_next_[k] < self.kinds[k].high_water && !out_of_tokens()) {
            send_delta(get(self, kind, broadcast_next_[k]), nullptr, ctx, send);
            ++broadcast_next_[k];
        }
    }
    // 4. Answers to pulls, round-robin over peers, one delta at a time.
    const std::size_t np = peers_.size();
    bool progress = true;
    while (progress && !out_of_tokens()) {
        progress = false;
        for (std::size_t j = 0; j < np && tokens_ > 0.0; ++j) {
            Peer& p = peers_[(serve_cursor_ + j) % np];
            if (!p.used || p.n_serve == 0) continue;
            Task& t = p.serve[0];
            const Origin* o = find_origin(t.origin);
            // The lowest wanted seq we hold; those we do not hold are skipped.
            while (o != nullptr && t.want != 0) {
                const int bit = std::countr_zero(t.want);
                t.want &= t.want - 1;
                const std::uint32_t seq = t.first + static_cast<std::uint32_t>(bit);
                if (!held(*o, t.kind, seq)) continue;
                const Endpoint ep = p.endpoint;
                if (send_delta(get(*o, t.kind, seq), &ep, ctx, send)) ++counters_.pulls_served;
                progress = true;
                break;
            }
            if (o == nullptr || t.want == 0) {
                for (int i = 1; i < p.n_serve; ++i) p.serve[i - 1] = p.serve[i];
                --p.n_serve;
                progress = true;
            }
        }
        serve_cursor_ = (serve_cursor_ + 1) % np;
    }
}

void Node::take_impl(void* ctx, DeliverFn deliver) {
    for (std::size_t i = 1; i < origins_.size(); ++i) {
        Origin& o = origins_[i];
        if (!o.used) continue;
        for (int k = 0; k < kKinds; ++k) {
            KindStore& ks = o.kinds[k];
            while (ks.delivered < ks.high_water) {
                const Delta d = get(o, static_cast<DeltaKind>(k + 1), ks.delivered);
                ++ks.delivered;
                deliver(ctx, d);
            }
        }
    }
}

}  // namespace ratslam::net
