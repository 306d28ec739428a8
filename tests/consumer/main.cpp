// The README's example program: read a BVH file, denoise its rotations, decompose them, write an
// archive, and check the round trip. Usage: consumer FILE.bvh OUT.h5
#include <cmath>
#include <cstdio>

#include <engine/qlift.hpp>

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: consumer FILE.bvh OUT.h5\n");
        return 64;
    }
    try {
        const qlift::BvhClip clip = qlift::read_bvh(argv[1]);
        const auto q = qlift::QuatView<const double>::contiguous(clip.rotations.data(), clip.frames, clip.joints);

        const qlift::QuatArray<double> clean =
            qlift::denoise(q, {.scheme = qlift::Scheme::linear, .levels = 4, .method = qlift::DenoiseMethod::zero, .zero = 2});
        const qlift::Decomposition<double> d = qlift::decompose(clean.view(), {.scheme = qlift::Scheme::haar, .levels = 3});
        const qlift::QuatArray<double> back = qlift::reconstruct(d);

        double worst = 0;  // 1 - |a.b| = 1 - cos(angle / 2) between the rotations a and b
        for (std::size_t i = 0; i < back.data.size(); i += 4) {
            const double* a = &clean.data[i];
            const double* b = &back.data[i];
            const double dot = std::abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
            worst = std::fmax(worst, 1 - dot);
        }
        qlift::ArchiveOutput out(argv[2], true);
        out.add_clip<double>("clean", clean.view(), clip.frame_rate, qlift::Precision::f32, clip.joint_names);
        out.commit();
        std::printf("%zu frames x %zu joints; coarse %zu rows; round trip: 1 - |a.b| <= %.3g\n", clip.frames, clip.joints,
                    d.coarse.frames, worst);
        return worst < 1e-12 ? 0 : 1;
    } catch (const qlift::InputError& e) {
        std::fprintf(stderr, "consumer: bad input: %s\n", e.what());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "consumer: %s\n", e.what());
    }
    return 1;
}
