// Perfect reconstruction through the archive: a clip whose joints turn 90° and 180° per frame
// (neighbouring evens of the linear scheme a 180° turn apart), imported from BVH text written
// here, decomposed by `qlift decompose --arch A` and rebuilt by `qlift reconstruct --arch B`
// for every pair of architectures this CPU runs, in float and double.

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "kernels/cpu.hpp"
#include "tests/fixtures/quat_testing.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

// This build's architectures by name (base/arch.hpp).
const std::vector<std::string> arch_names = [] {
    std::vector<std::string> r;
    for (Arch a : all_archs) r.emplace_back(arch_name(a));
    return r;
}();

int run(const std::string& args, const testing::TempDir& dir) {
    const std::string cmd = std::string(QLIFT_CLI_PATH) + " " + args + " >" + (dir / "out.txt").string() + " 2>" +
                            (dir / "err.txt").string();
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

bool arch_runs_here(const std::string& name) { return arch_supported(*parse_arch(name)); }

// A root that stays put and three joints: Z turns 90° per frame, X turns 180° per frame, and Y
// turns 90.0001° per frame (evens just inside the float band).
void write_spinning_bvh(const std::filesystem::path& p, int frames) {
    std::ofstream f(p);
    f << "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
    for (const char* j : {"A", "B", "C"})
        f << "\tJOINT " << j << "\n\t{\n\t\tOFFSET 0 1 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
          << "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n";
    f << "}\nMOTION\nFrames: " << frames << "\nFrame Time: 0.01\n";
    auto wrap = [](double deg) { return std::remainder(deg, 360.0); };
    for (int i = 0; i < frames; ++i) {
        f << "0 0 0 0 0 0 ";
        f << wrap(90.0 * i) << " 3 0 ";         // A: Z spins 90°/frame, X tilted 3°
        f << "0 " << wrap(180.0 * i) << " 0 ";  // B: X spins 180°/frame
        f << "10 0 " << wrap(90.0001 * i) << "\n";
    }
}

TEST(CliExactness, DecomposeOnOneArchitectureReconstructOnAnother) {
    const testing::TempDir dir("cli-exactness");
    write_spinning_bvh(dir / "spin.bvh", 67);
    for (const char* precision : {"float", "double"}) {
        const std::string in = (dir / (std::string("spin_") + precision + ".h5")).string();
        ASSERT_EQ(run("import " + (dir / "spin.bvh").string() + " " + in + " --precision " + precision, dir), 0);
        const io::ArchiveReader original(in);
        const auto clip = original.clips().at(0);
        const auto expected = original.rotations<double>(clip);
        for (const std::string& fwd : arch_names) {
            if (!arch_runs_here(fwd)) continue;
            for (const char* scheme : {"linear", "haar"}) {
                const std::string w = (dir / "w.h5").string();
                ASSERT_EQ(run("decompose " + in + " " + w + " --force --scheme " + scheme + " --levels 5 --arch " + fwd, dir), 0);
                for (const std::string& inv : arch_names) {
                    if (!arch_runs_here(inv)) continue;
                    const std::string r = (dir / "r.h5").string();
                    ASSERT_EQ(run("reconstruct " + w + " " + r + " --force --arch " + inv, dir), 0);
                    const auto back = io::ArchiveReader(r).rotations<double>(clip);
                    ASSERT_EQ(back.data.size(), expected.data.size());
                    double worst = 0;
                    for (std::size_t i = 0; i < expected.data.size(); i += 4) {
                        const Quat<double> a{expected.data[i], expected.data[i + 1], expected.data[i + 2], expected.data[i + 3]};
                        const Quat<double> b{back.data[i], back.data[i + 1], back.data[i + 2], back.data[i + 3]};
                        worst = std::max(worst, testing::rotation_distance(a, b));
                    }
                    EXPECT_LE(worst, std::string(precision) == "float" ? 2e-5 : 1e-12)
                        << precision << ", " << scheme << ", decomposed on " << fwd << ", reconstructed on " << inv;
                }
            }
        }
    }
}

}  // namespace
}  // namespace qlift
