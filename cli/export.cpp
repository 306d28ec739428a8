// qlift export: clips back to BVH, each file written whole or not at all.

#include <memory>

#include "cli/commands.hpp"
#include "io/bvh_write.hpp"

namespace qlift::cli {

void run_export(const ExportArgs& a) {
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    std::error_code ec;
    fs::create_directories(a.out_dir, ec);
    if (ec || !fs::is_directory(a.out_dir)) throw UserError(a.out_dir + ": cannot create the folder (" + ec.message() + ")");
    if (!a.force)  // refuse before writing anything rather than after half the clips
        for (const auto& c : clips)
            if (fs::exists(fs::path(a.out_dir) / (c + ".bvh")))
                throw UserError((fs::path(a.out_dir) / (c + ".bvh")).string() + ": exists (use --force to overwrite)");
    Progress progress(clips.size(), "clips");
    run_clips(clips, thread_count(a.exec.threads), [&](const std::string& c) {
        auto motion = std::make_shared<io::BvhMotion>(io::motion_from_clip(in, c));
        auto text = std::make_shared<std::string>();
        return ClipTask{[motion, text] { *text = io::format_bvh(*motion); },
                        [&, motion, text, c] {
                            const fs::path file = fs::path(a.out_dir) / (c + ".bvh");
                            io::write_bvh_text(file, *text, a.force);
                            progress.step(file.string() + ": " + std::to_string(motion->frames) + " frames, " +
                                          std::to_string(motion->joints.size()) + " joints");
                        }};
    });
    progress.finish();
    std::printf("exported %zu clip%s to %s\n", clips.size(), clips.size() == 1 ? "" : "s", a.out_dir.c_str());
}

}  // namespace qlift::cli
