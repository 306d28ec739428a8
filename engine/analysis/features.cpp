#include "engine/analysis/features.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "base/levels.hpp"
#include "base/quat.hpp"
#include "engine/transform/transform.hpp"

namespace qlift {

namespace {

constexpr double energy_floor = 1e-10;

Quat<double> at(const QuatPlanes<double>& q, std::size_t row, std::size_t lane) noexcept {
    const std::size_t o = row * q.stride() + lane;
    return {q.plane(0)[o], q.plane(1)[o], q.plane(2)[o], q.plane(3)[o]};
}

// The nearest-rank 90th percentile: the ceil(0.9 n)-th smallest; 0 for no values.
double p90(std::vector<double>& v) {
    if (v.empty()) return 0;
    const std::size_t rank = std::size_t(std::ceil(0.9 * double(v.size())));
    const std::size_t k = std::max<std::size_t>(rank, 1) - 1;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
}

// Rotation vector 2 log(q) of the shortest-arc representative.
Quat<double> rotation_vector(const Quat<double>& q) noexcept {
    const Quat<double> l = log(shortest_arc(q));
    return {0, 2 * l.x, 2 * l.y, 2 * l.z};
}

}  // namespace

const std::vector<std::string>& detail_statistics() {
    static const std::vector<std::string> s = {"log_energy", "mean", "std", "p90"};
    return s;
}
const std::vector<std::string>& coarse_statistics() {
    static const std::vector<std::string> s = {"mean_x",   "mean_y",   "mean_z",     "spread",   "range",    "spread_x",
                                               "spread_y", "spread_z", "speed_mean", "speed_p90"};
    return s;
}

std::size_t columns_per_joint(int levels) {
    return std::size_t(levels) * detail_statistics().size() + coarse_statistics().size();
}

std::vector<std::string> feature_columns(const std::vector<std::string>& joints, int levels) {
    std::vector<std::string> c;
    c.reserve(joints.size() * columns_per_joint(levels));
    for (const auto& j : joints) {
        for (int l = 1; l <= levels; ++l)
            for (const auto& s : detail_statistics()) c.push_back(j + "/" + std::to_string(l) + "/" + s);
        for (const auto& s : coarse_statistics()) c.push_back(j + "/coarse/" + s);
    }
    return c;
}

template <class T>
void window_features(const QuatPlanes<T>& q, std::size_t first, std::size_t count, const FeatureOptions& o, float* out) {
    const std::size_t lanes = q.lanes();
    // The window in double: statistics of float data are summed in double anyway, and the
    // decomposition's rounding then does not depend on the stored precision.
    QuatPlanes<double> w(count, lanes);
    for (std::size_t p = 0; p < 4; ++p)
        for (std::size_t f = 0; f < count; ++f)
            for (std::size_t l = 0; l < lanes; ++l) w.plane(p)[f * w.stride() + l] = q.plane(p)[(first + f) * q.stride() + l];
    const int levels = std::min(o.levels, max_levels(count));
    if (levels > 0) {
        Exec serial = o.exec;
        serial.threads = 1;
        forward(w, o.scheme, levels, serial);
    }
    const std::size_t per = columns_per_joint(o.levels);
    const Band cb = coarse_band(count, levels);
    const double coarse_rate = o.rate / double(std::size_t(1) << levels);
    std::vector<double> theta;
    for (std::size_t l = 0; l < lanes; ++l) {
        float* f = out + l * per;
        for (int j = 1; j <= o.levels; ++j, f += 4) {
            if (j > levels) {
                f[0] = float(std::log(energy_floor)), f[1] = f[2] = f[3] = 0;
                continue;
            }
            const Band b = detail_band(count, j);
            theta.clear();
            double s = 0, s2 = 0;
            for (std::size_t i = 0; i < b.count; ++i) {
                const Quat<double> d = at(w, b.first + i * b.step, l);
                const double t = 2 * std::atan2(std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z), std::abs(d.w));
                theta.push_back(t);
                s += t, s2 += t * t;
            }
            const double n = double(b.count), mean = s / n;
            f[0] = float(std::log(s2 / n + energy_floor));
            f[1] = float(mean);
            f[2] = float(std::sqrt(std::max(0.0, s2 / n - mean * mean)));
            f[3] = float(p90(theta));
        }
        // Coarse: mean rotation, spread, speed.
        const Quat<double> c0 = at(w, cb.first, l);
        Quat<double> sum{0, 0, 0, 0};
        for (std::size_t i = 0; i < cb.count; ++i) sum = sum + align_to(c0, at(w, cb.first + i * cb.step, l));
        const Quat<double> mu = normalize(sum);
        const Quat<double> mv = rotation_vector(mu);
        double a2 = 0, amax = 0, sx = 0, sy = 0, sz = 0;
        for (std::size_t i = 0; i < cb.count; ++i) {
            const Quat<double> c = at(w, cb.first + i * cb.step, l);
            const double a = angle_between(mu, c);
            a2 += a * a;
            amax = std::max(amax, a);
            const Quat<double> r = rotation_vector(conj_mul(mu, c));
            sx += r.x * r.x, sy += r.y * r.y, sz += r.z * r.z;
        }
        theta.clear();
        for (std::size_t i = 0; i + 1 < cb.count; ++i)
            theta.push_back(angle_between(at(w, cb.first + i * cb.step, l), at(w, cb.first + (i + 1) * cb.step, l)) *
                            coarse_rate);
        double speed = 0;
        for (double v : theta) speed += v;
        const double n = double(cb.count);
        f[0] = float(mv.x), f[1] = float(mv.y), f[2] = float(mv.z);
        f[3] = float(std::sqrt(a2 / n));
        f[4] = float(amax);
        f[5] = float(std::sqrt(sx / n)), f[6] = float(std::sqrt(sy / n)), f[7] = float(std::sqrt(sz / n));
        f[8] = float(theta.empty() ? 0.0 : speed / double(theta.size()));
        f[9] = float(p90(theta));
    }
}

namespace {
void check_parents(const std::vector<int>& parents, std::size_t lanes) {
    if (parents.size() != lanes)
        throw std::invalid_argument("parents: " + std::to_string(parents.size()) + " entries for " + std::to_string(lanes) +
                                    " joints");
    for (std::size_t j = 0; j < parents.size(); ++j)
        if (parents[j] < -1 || parents[j] >= int(j))
            throw std::invalid_argument("parents: joint " + std::to_string(j) + " has parent " + std::to_string(parents[j]) +
                                        " (expected -1 or an earlier joint)");
}
}  // namespace

template <class T>
QuatPlanes<T> feature_lanes(const QuatPlanes<T>& q, const std::vector<int>& parents, JointFrame frame) {
    if (frame == JointFrame::local) return q.clone();
    check_parents(parents, q.lanes());
    std::vector<std::size_t> body;  // non-root joints
    for (std::size_t j = 0; j < parents.size(); ++j)
        if (parents[j] >= 0) body.push_back(j);
    const std::size_t local = frame == JointFrame::both ? q.lanes() : 0;
    QuatPlanes<T> out(q.frames(), local + body.size());
    std::vector<Quat<double>> g(q.lanes());
    for (std::size_t f = 0; f < q.frames(); ++f) {
        auto get = [&](std::size_t l) {
            const std::size_t o = f * q.stride() + l;
            return Quat<double>{q.plane(0)[o], q.plane(1)[o], q.plane(2)[o], q.plane(3)[o]};
        };
        auto put = [&](std::size_t l, const Quat<double>& v) {
            const std::size_t o = f * out.stride() + l;
            out.plane(0)[o] = T(v.w), out.plane(1)[o] = T(v.x), out.plane(2)[o] = T(v.y), out.plane(3)[o] = T(v.z);
        };
        // g_j: the joint's rotation relative to the root (a root's child: its own rotation).
        for (std::size_t j = 0; j < parents.size(); ++j) {
            const int p = parents[j];
            g[j] = p < 0 ? identity<double>() : normalize(g[std::size_t(p)] * get(j));
        }
        for (std::size_t l = 0; l < local; ++l) put(l, get(l));
        for (std::size_t k = 0; k < body.size(); ++k) put(local + k, g[body[k]]);
    }
    return out;
}

std::vector<std::string> feature_lane_names(const std::vector<std::string>& joints, const std::vector<int>& parents,
                                            JointFrame frame) {
    std::vector<std::string> n;
    if (frame != JointFrame::root) n = joints;
    if (frame == JointFrame::local) return n;
    check_parents(parents, joints.size());
    for (std::size_t j = 0; j < joints.size(); ++j)
        if (parents[j] >= 0) n.push_back(joints[j] + "@root");
    return n;
}

template QuatPlanes<float> feature_lanes(const QuatPlanes<float>&, const std::vector<int>&, JointFrame);
template QuatPlanes<double> feature_lanes(const QuatPlanes<double>&, const std::vector<int>&, JointFrame);
template void window_features(const QuatPlanes<float>&, std::size_t, std::size_t, const FeatureOptions&, float*);
template void window_features(const QuatPlanes<double>&, std::size_t, std::size_t, const FeatureOptions&, float*);

std::vector<std::size_t> kept_feature_columns(const std::vector<std::string>& columns, bool all_statistics) {
    std::vector<std::size_t> keep;
    for (std::size_t c = 0; c < columns.size(); ++c) {
        const std::string& name = columns[c];
        // "<lane>/<level>/<stat>": the lane (a joint name may hold '/'), level and statistic from the right.
        const std::size_t s2 = name.rfind('/'), s1 = name.rfind('/', s2 - 1);
        const std::string lane = name.substr(0, s1), level = name.substr(s1 + 1, s2 - s1 - 1), stat = name.substr(s2 + 1);
        const bool coarse = level == "coarse";
        const bool root_lane = lane.size() > 5 && lane.compare(lane.size() - 5, 5, "@root") == 0;
        if (all_statistics || coarse || (!root_lane && stat == "log_energy")) keep.push_back(c);
    }
    return keep;
}

}  // namespace qlift
