// qlift denoise and the position channels: by default the threshold methods denoise each joint's
// position channels (the translations components its channels give it) and report the estimated
// position noise; --rotations-only leaves the translations bit for bit; the rotations are the same
// bits either way; --zero never changes the translations (and accepts --rotations-only).

#include <cstring>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "tests/fixtures/cli_testing.hpp"

namespace fs = std::filesystem;

namespace {

const std::string data_dir = QLIFT_TEST_DATA_DIR;
using Result = qlift::testing::CliResult;

class CliPositions : public qlift::testing::CliFixture {
protected:
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    std::string imported() const {
        const std::string a = path("in.h5");
        if (!fs::exists(a)) {
            EXPECT_EQ(qlift("import " + data_dir + "/louise.bvh " + a).status, 0);
        }
        return a;
    }
    static std::vector<double> values(const std::string& file, const std::string& name) {
        return qlift::io::ArchiveReader(file).read_dataset<double>("louise", name);
    }
    static bool same(const std::vector<double>& a, const std::vector<double>& b) {
        return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
    }
};

TEST_F(CliPositions, DefaultDenoisesTheRootsPositionsOnly) {
    const std::string a = imported(), d = path("d.h5"), r = path("r.h5");
    for (const std::string opts : {"", "--threshold hard --rule universal --shifts 2", "--tau 0.5"}) {
        SCOPED_TRACE(opts);
        const Result x = qlift("denoise " + a + " " + d + " --force " + opts);
        ASSERT_EQ(x.status, 0) << x.err;
        EXPECT_NE(x.out.find("estimated position noise"), std::string::npos) << x.out;
        const Result y = qlift("denoise " + a + " " + r + " --force --rotations-only " + opts);
        ASSERT_EQ(y.status, 0) << y.err;
        EXPECT_EQ(y.out.find("position noise"), std::string::npos) << y.out;
        // The rotations: the same bits with and without the positions.
        EXPECT_TRUE(same(values(d, "rotations"), values(r, "rotations")));
        // --rotations-only: the translations as they were.
        const std::vector<double> t = values(a, "translations"), td = values(d, "translations");
        EXPECT_TRUE(same(values(r, "translations"), t));
        // Only the root (louise's only joint with position channels) moved, by about the noise.
        const std::size_t joints = 18, frames = t.size() / (3 * joints);
        double most = 0;
        bool root_changed = false;
        for (std::size_t f = 0; f < frames; ++f)
            for (std::size_t j = 0; j < joints; ++j)
                for (std::size_t c = 0; c < 3; ++c) {
                    const std::size_t i = (f * joints + j) * 3 + c;
                    if (j > 0) {
                        ASSERT_EQ(std::memcmp(&t[i], &td[i], sizeof(double)), 0) << f << " " << j;
                    }
                    root_changed |= t[i] != td[i];
                    most = std::max(most, std::abs(t[i] - td[i]));
                }
        EXPECT_TRUE(root_changed);
        EXPECT_LT(most, 0.5);  // cm: louise's position noise is about 0.02 cm
    }
}

TEST_F(CliPositions, ZeroLeavesTheTranslations) {
    const std::string a = imported(), d = path("d.h5"), e = path("e.h5");
    const Result x = qlift("denoise " + a + " " + d + " --zero 2 --levels 3");
    ASSERT_EQ(x.status, 0) << x.err;
    EXPECT_TRUE(same(values(d, "translations"), values(a, "translations")));
    // --rotations-only is what --zero does anyway: accepted, the same bits.
    const Result y = qlift("denoise " + a + " " + e + " --zero 2 --levels 3 --rotations-only");
    ASSERT_EQ(y.status, 0) << y.err;
    EXPECT_TRUE(same(values(e, "rotations"), values(d, "rotations")));
    EXPECT_TRUE(same(values(e, "translations"), values(a, "translations")));
}

}  // namespace
