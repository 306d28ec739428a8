// The example programs of README.md and docs/cpp-api.md: read a BVH file, denoise its rotations, decompose them, write an
// archive, and check the round trip; then the archive jobs: import the BVH file into an archive
// and denoise that archive (beside OUT.h5: OUT.imported.h5, OUT.denoised.h5), with progress.
// Usage: consumer FILE.bvh OUT.h5
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <engine/api/qlift.hpp>

namespace {

// Progress of a job: one line per clip.
struct Lines : qlift::JobObserver {
    std::size_t clips = 0;
    void clip_done(const qlift::JobClip& c) override {
        ++clips;
        std::printf("  %s: %zu frames\n", c.clip.c_str(), c.frames);
    }
};

// Import, then denoise the archive (the automatic default of `qlift denoise`); the job's
// rotations are what qlift::denoise gives on the imported ones. Returns the exit status.
int archive_jobs(const char* bvh, const std::filesystem::path& out) {
    const std::filesystem::path imported = std::filesystem::path(out).replace_extension(".imported.h5");
    const std::filesystem::path denoised = std::filesystem::path(out).replace_extension(".denoised.h5");
    Lines lines;
    const qlift::ImportResult i =
        qlift::import_bvh({.inputs = {bvh}, .out = imported, .overwrite = true}, {.observer = &lines});
    qlift::ArchiveJob job;
    job.in = imported;
    job.out = denoised;
    job.overwrite = true;
    const qlift::ArchiveJobResult d = qlift::run_archive_job(job, {.observer = &lines});
    const qlift::Archive in(imported), den(denoised);
    const std::string clip = in.clips().at(0);
    const qlift::QuatArray<float> q = in.rotations<float>(clip);
    const bool same = qlift::denoise(q.view()).data == den.rotations<float>(clip).data;
    std::printf("archive jobs: imported %zu clip(s), denoised %zu (estimated noise %.3g rad); %s the per-array denoise\n",
                i.clips, d.clips, d.noise, same ? "bitwise" : "NOT");
    return same && lines.clips == 2 ? 0 : 1;
}

}  // namespace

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
        if (worst >= 1e-12) return 1;
        return archive_jobs(argv[1], argv[2]);
    } catch (const qlift::InputError& e) {
        std::fprintf(stderr, "consumer: bad input: %s\n", e.what());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "consumer: %s\n", e.what());
    }
    return 1;
}
