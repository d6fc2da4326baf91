#include "ratslam/local_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "ratslam/angles.hpp"
#include "ratslam/worker_pool.hpp"

namespace ratslam {

namespace {

constexpr float kPiF = static_cast<float>(kPi);

// OpenRatSLAM skips stored templates whose mean differs from the current one
// by more than the match threshold plus this margin.
constexpr float kMeanFilterMargin = 0.005f;

// vt_match_threads as a thread count: 0 = one per core, within [1, 64].
unsigned resolve_threads(int threads) {
    if (threads == 0) threads = static_cast<int>(std::min(std::thread::hardware_concurrency(), 64u));
    return static_cast<unsigned>(std::clamp(threads, 1, kMaxMatchThreads));
}

int resolve_max(int max_value, int full) { return max_value < 0 ? full : std::min(max_value, full); }

std::uint8_t quantise(float v) {
    const float c = std::clamp(v, 0.0f, 1.0f);
    return static_cast<std::uint8_t>(std::lround(c * 255.0f));
}

}  // namespace

TemplateStore::TemplateStore(std::uint32_t capacity, int width, int height)
    : capacity_(capacity),
      width_(width),
      height_(height),
      pixels_(static_cast<std::size_t>(capacity) * static_cast<std::size_t>(width * height)),
      info_(capacity),
      index_(capacity) {}

std::uint32_t TemplateStore::add(GlobalId id, const std::uint8_t* pixels, const Info& info) {
    if (full()) return kNone;
    const std::uint32_t index = size_++;
    std::memcpy(pixels_.data() + static_cast<std::size_t>(index) * static_cast<std::size_t>(cells()),
                pixels, static_cast<std::size_t>(cells()));
    info_[index] = info;
    info_[index].id = id;
    index_.insert(id, index);
    return index;
}

std::uint32_t TemplateStore::find(GlobalId id) const {
    return index_.find(id, [this](std::uint32_t i) { return info_[i].id; });
}

void TemplateStore::clear() {
    size_ = 0;
    index_.clear();
}

LocalView::LocalView(const LocalViewParams& params, int image_width, int image_height)
    : p_(params),
      image_width_(image_width),
      image_height_(image_height),
      tx_(params.template_x_size),
      ty_(params.template_y_size),
      x0_(params.image_crop_x_min),
      x1_(resolve_max(params.image_crop_x_max, image_width)),
      y0_(params.image_crop_y_min),
      y1_(resolve_max(params.image_crop_y_max, image_height)),
      block_w_((x1_ - x0_) / tx_),
      block_h_((y1_ - y0_) / ty_),
      panoramic_(params.vt_panoramic != 0),
      mean_gate_(static_cast<float>(std::max(params.vt_match_threshold, peer_match_threshold(params))) +
                 kMeanFilterMargin),
      work_(static_cast<std::size_t>(tx_ * ty_)),
      patch_(static_cast<std::size_t>(tx_ * ty_)),
      current_(static_cast<std::size_t>(tx_ * ty_)),
      pool_(resolve_threads(params.vt_match_threads)) {}

void LocalView::make_template(const ImageView& image) {
    // Block averages, leftovers at the right and bottom dropped (OpenRatSLAM).
    const float block_scale = 1.0f / (255.0f * static_cast<float>(block_w_ * block_h_));
    for (int ty = 0; ty < ty_; ++ty) {
        for (int tx = 0; tx < tx_; ++tx) {
            std::uint32_t sum = 0;
            for (int y = 0; y < block_h_; ++y) {
                const std::uint8_t* row = image.row(y0_ + ty * block_h_ + y) + x0_ + tx * block_w_;
                for (int x = 0; x < block_w_; ++x) sum += row[x];
            }
            work_[static_cast<std::size_t>(ty * tx_ + tx)] = static_cast<float>(sum) * block_scale;
        }
    }
    const std::size_t n = work_.size();

    if (p_.vt_normalisation > 0.0) {
        float mean = 0.0f;
        for (float v : work_) mean += v;
        mean /= static_cast<float>(n);
        if (mean > 0.0f) {
            const float gain = static_cast<float>(p_.vt_normalisation) / mean;
            for (float& v : work_) v = std::clamp(v * gain, 0.0f, 1.0f);
        }
    }

    if (p_.vt_patch_normalise > 0) {
        const int r = p_.vt_patch_normalise;
        const float min_std = static_cast<float>(p_.vt_min_patch_normalisation_std);
        for (int y = 0; y < ty_; ++y) {
            for (int x = 0; x < tx_; ++x) {
                // Neighbourhood clamped at the borders.
                const int ya = std::max(0, y - r), yb = std::min(ty_ - 1, y + r);
                const int xa = std::max(0, x - r), xb = std::min(tx_ - 1, x + r);
                float sum = 0.0f, sum2 = 0.0f;
                for (int yy = ya; yy <= yb; ++yy)
                    for (int xx = xa; xx <= xb; ++xx) {
                        const float v = work_[static_cast<std::size_t>(yy * tx_ + xx)];
                        sum += v;
                        sum2 += v * v;
                    }
                const float count = static_cast<float>((yb - ya + 1) * (xb - xa + 1));
                const float mu = sum / count;
                const float var = std::max(0.0f, sum2 / count - mu * mu);
                const float sigma = std::sqrt(var);
                const float v = work_[static_cast<std::size_t>(y * tx_ + x)];
                float out = 0.5f;
                if (sigma > min_std && sigma > 0.0f)
                    out = std::clamp(((v - mu) / sigma + 3.0f) / 6.0f, 0.0f, 1.0f);
                patch_[static_cast<std::size_t>(y * tx_ + x)] = out;
            }
        }
        std::copy(patch_.begin(), patch_.end(), work_.begin());
    }

    std::uint32_t total = 0;
    for (std::size_t i = 0; i < n; ++i) {
        current_[i] = quantise(work_[i]);
        total += current_[i];
    }
    current_mean_ = static_cast<float>(total) / (255.0f * static_cast<float>(n));
}

int LocalView::offset_count() const {
    const int step = std::max(1, p_.vt_step_match);
    if (panoramic_) return (tx_ + step - 1) / step;
    return (2 * p_.vt_shift_match) / step + 1;
}

int LocalView::offset_value(int k) const { return k * std::max(1, p_.vt_step_match); }

namespace {

// The kernels as function objects, so match_with inlines them.
struct ScalarSad {
    std::uint32_t operator()(const std::uint8_t* a, const std::uint8_t* b, int n) const {
        return sad_scalar(a, b, static_cast<std::size_t>(n));
    }
};
struct VectorSad {
    std::uint32_t operator()(const std::uint8_t* a, const std::uint8_t* b, int n) const {
        return sad_vector(a, b, static_cast<std::size_t>(n));
    }
};

}  // namespace

template <typename Sad>
std::uint32_t LocalView::sad_at(const std::uint8_t* cur, const std::uint8_t* stored, int offset,
                                std::uint32_t give_up_above, Sad sad) const {
    std::uint32_t total = 0;
    if (panoramic_) {
        // Current column x against stored column (x + offset) mod X: two runs.
        const int first = tx_ - offset;
        for (int y = 0; y < ty_; ++y) {
            const std::uint8_t* c = cur + y * tx_;
            const std::uint8_t* s = stored + y * tx_;
            total += sad(c, s + offset, first);
            total += sad(c + first, s, offset);
            if (total > give_up_above) return total;  // early exit: cannot win any more
        }
    } else {
        const int shift = p_.vt_shift_match;
        const int width = tx_ - 2 * shift;
        for (int y = 0; y < ty_; ++y) {
            total += sad(cur + y * tx_ + shift, stored + y * tx_ + offset, width);
            if (total > give_up_above) return total;
        }
    }
    return total;
}

std::uint32_t LocalView::sad_with_kernel(const std::uint8_t* cur, const std::uint8_t* stored, int offset,
                                         std::uint32_t give_up_above) const {
    if (kernel_ == SadKernel::scalar) return sad_at(cur, stored, offset, give_up_above, ScalarSad{});
    return sad_at(cur, stored, offset, give_up_above, VectorSad{});
}

float LocalView::difference(const std::uint8_t* current, const std::uint8_t* stored, int offset) const {
    const int width = panoramic_ ? tx_ : tx_ - 2 * p_.vt_shift_match;
    const std::uint32_t sad = sad_with_kernel(current, stored, offset, 0xFFFFFFFFu);
    return static_cast<float>(sad) / (255.0f * static_cast<float>(width * ty_));
}

double LocalView::forward_turn(const std::uint8_t* view, const std::uint8_t* stored, const ViewMatch& m,
                               double camera_fov_deg) const {
    if (panoramic_ || m.index == kNone || image_width_ <= 0) return 0.0;
    const int step = std::max(1, p_.vt_step_match);
    const int offset = p_.vt_shift_match - m.shift;  // the offset match found (shift = S - offset)
    double shift = m.shift;
    if (offset - step >= 0 && offset + step <= 2 * p_.vt_shift_match) {
        const double before = difference(view, stored, offset - step);
        const double here = difference(view, stored, offset);
        const double after = difference(view, stored, offset + step);
        const double curvature = before - 2.0 * here + after;
        // The vertex lies towards the lower side; a larger offset is a
        // smaller shift.
        if (curvature > 0.0) shift -= step * std::clamp((before - after) / (2.0 * curvature), -0.5, 0.5);
    }
    // A column averages block_w_ of the image's pixels.
    return shift * camera_fov_deg * kPi / 180.0 * block_w_ / image_width_;
}

float LocalView::error_against(const TemplateStore& store, std::uint32_t index) const {
    return error_between(current_.data(), store.pixels(index));
}

float LocalView::error_between(const std::uint8_t* view, const std::uint8_t* stored) const {
    float best = 2.0f;
    for (int k = 0; k < offset_count(); ++k) best = std::min(best, difference(view, stored, offset_value(k)));
    return best;
}

bool LocalView::passes_mean_filter(float view_mean, float stored_mean) const {
    return !(std::fabs(stored_mean - view_mean) > mean_gate_);
}

template <typename Sad>
LocalView::RangeBest LocalView::match_range(const std::uint8_t* view, float view_mean, const TemplateStore& store,
                                            std::uint32_t begin, std::uint32_t end,
                                            std::atomic<std::uint32_t>* shared, Sad sad, int skip_robot) const {
    RangeBest best;
    const int offsets = offset_count();
    for (std::uint32_t t = begin; t < end; ++t) {
        if (!passes_mean_filter(view_mean, store.info(t).mean)) continue;
        if (static_cast<int>(store.info(t).id.robot) == skip_robot) continue;
        const std::uint8_t* stored = store.pixels(t);
        for (int k = 0; k < offsets; ++k) {
            const int offset = offset_value(k);
            // Strictly better only: the first minimum wins, so early exit at
            // ">= best" gives the same answer as the exhaustive search.
            std::uint32_t give_up_above = best.sad == 0 ? 0 : best.sad - 1;
            // The best SAD any range (this one included) has completed so
            // far: a SAD above it cannot win, one equal to it still can (an
            // earlier range wins a tie), so the bound admits ties with it. Any value read is a complete SAD of some
            // template, never below the overall minimum, so the template that
            // wins overall is never cut short in its own range.
            std::uint32_t others = 0xFFFFFFFFu;
            if (shared != nullptr) {
                others = shared->load(std::memory_order_relaxed);
                if (others < give_up_above) give_up_above = others;
            }
            const std::uint32_t total = sad_at(view, stored, offset, give_up_above, sad);
            // total <= give_up_above: it ran to the end (a complete SAD).
            if (total < best.sad && total <= others) {
                best.sad = total;
                best.index = t;
                best.offset = offset;
                if (shared != nullptr) {
                    std::uint32_t seen = others;
                    while (total < seen &&
                           !shared->compare_exchange_weak(seen, total, std::memory_order_relaxed)) {
                    }
                }
            }
        }
    }
    return best;
}

ViewMatch LocalView::finish(const RangeBest& range) const {
    ViewMatch best;
    if (range.index == kNone) return best;
    const int width = panoramic_ ? tx_ : tx_ - 2 * p_.vt_shift_match;
    const float norm = 255.0f * static_cast<float>(width * ty_);
    best.index = range.index;
    best.error = static_cast<float>(range.sad) / norm;
    const int best_offset = range.offset;
    if (panoramic_) {
        // Columns run clockwise (left to right as seen), 360 degrees across the
        // width: a view turned left by a moves the scene right by a*X/2pi.
        int o = best_offset;
        if (o > tx_ / 2) o -= tx_;
        best.shift = -o;
        float rel = -2.0f * kPiF * static_cast<float>(best_offset) / static_cast<float>(tx_);
        while (rel <= -kPiF) rel += 2.0f * kPiF;
        while (rel > kPiF) rel -= 2.0f * kPiF;
        best.relative_heading = rel;
    } else {
        best.shift = p_.vt_shift_match - best_offset;
    }
    return best;
}

namespace {

// One parallel match: what every part reads, and a slot per part for its
// range's best. Lives on the caller's stack for the duration of run().
template <typename Sad, typename RangeBest>
struct ParallelMatch {
    ParallelMatch(const LocalView* l, const std::uint8_t* v, float mean, const TemplateStore* s, Sad k, unsigned n,
                  int skip)
        : lv(l), view(v), view_mean(mean), store(s), sad(k), parts(n), skip_robot(skip) {}
    const LocalView* lv;
    const std::uint8_t* view;
    float view_mean;
    const TemplateStore* store;
    Sad sad;
    unsigned parts;
    int skip_robot;
    std::atomic<std::uint32_t> shared{0xFFFFFFFFu};
    RangeBest results[kMaxMatchThreads];
};

// Part p of `parts` searches templates [n p / parts, n (p + 1) / parts):
// fixed contiguous ranges in store order, which depend only on n and parts.
std::uint32_t range_start(std::uint32_t n, unsigned part, unsigned parts) {
    return static_cast<std::uint32_t>(static_cast<std::uint64_t>(n) * part / parts);
}

}  // namespace

template <typename Sad>
void LocalView::match_part(void* context, unsigned part) noexcept {
    auto& job = *static_cast<ParallelMatch<Sad, RangeBest>*>(context);
    const std::uint32_t n = job.store->size();
    job.results[part] = job.lv->match_range(job.view, job.view_mean, *job.store, range_start(n, part, job.parts),
                                            range_start(n, part + 1, job.parts), &job.shared, job.sad,
                                            job.skip_robot);
}

template <typename Sad>
ViewMatch LocalView::match_with(const std::uint8_t* view, float view_mean, const TemplateStore& store, Sad sad,
                                int skip_robot) const {
    WorkerPool* pool = pool_.get();
    if (pool != nullptr && store.size() > 0) {
        ParallelMatch<Sad, RangeBest> job(this, view, view_mean, &store, sad, pool->parts(), skip_robot);
        if (pool->run(&LocalView::match_part<Sad>, &job)) {
            // Reduce in range order, strictly better only: the earliest range
            // wins a tie, as the earliest template does in one thread.
            RangeBest best;
            for (unsigned p = 0; p < job.parts; ++p)
                if (job.results[p].index != kNone && job.results[p].sad < best.sad) best = job.results[p];
            return finish(best);
        }
        // Another thread is matching with this pool right now: one thread.
    }
    return finish(match_range(view, view_mean, store, 0, store.size(), nullptr, sad, skip_robot));
}

ViewMatch LocalView::match(const std::uint8_t* view, float view_mean, const TemplateStore& store) const {
    if (kernel_ == SadKernel::scalar) return match_with(view, view_mean, store, ScalarSad{}, -1);
    return match_with(view, view_mean, store, VectorSad{}, -1);
}

ViewMatch LocalView::match_others(const TemplateStore& store, std::uint16_t robot) const {
    if (kernel_ == SadKernel::scalar) return match_with(current_.data(), current_mean_, store, ScalarSad{}, robot);
    return match_with(current_.data(), current_mean_, store, VectorSad{}, robot);
}

std::uint32_t LocalView::matches_within(const std::uint8_t* view, float view_mean, const TemplateStore& store,
                                        float threshold, std::uint32_t* out, std::uint32_t max) const {
    std::uint32_t found = 0;
    for (std::uint32_t i = 0; i < store.size(); ++i) {
        if (!passes_mean_filter(view_mean, store.info(i).mean)) continue;
        float best = 2.0f;
        for (int k = 0; k < offset_count() && best > threshold; ++k)
            best = std::min(best, difference(view, store.pixels(i), offset_value(k)));
        if (best > threshold) continue;
        if (found < max) out[found] = i;
        ++found;
    }
    return found;
}

void LocalView::set_match_threads(int threads) {
    const unsigned parts = resolve_threads(threads);
    if (parts != pool_.parts()) pool_ = MatchPoolHandle(parts);
}

MatchPoolHandle::MatchPoolHandle(unsigned parts) {
    if (parts > 1) pool_ = std::make_unique<WorkerPool>(parts);
}
MatchPoolHandle::MatchPoolHandle(const MatchPoolHandle& other) : MatchPoolHandle(other.parts()) {}
MatchPoolHandle& MatchPoolHandle::operator=(const MatchPoolHandle& other) {
    if (this != &other && parts() != other.parts()) {
        pool_.reset();
        if (other.parts() > 1) pool_ = std::make_unique<WorkerPool>(other.parts());
    }
    return *this;
}
MatchPoolHandle::MatchPoolHandle(MatchPoolHandle&& other) noexcept = default;
MatchPoolHandle& MatchPoolHandle::operator=(MatchPoolHandle&& other) noexcept = default;
MatchPoolHandle::~MatchPoolHandle() = default;
unsigned MatchPoolHandle::parts() const { return pool_ ? pool_->parts() : 1u; }

}  // namespace ratslam
