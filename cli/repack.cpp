// qlift repack: any archive — a sharded one (OUT linking into OUT.shards/<rank>.h5, written under
// mpirun) among them — as one self-contained file, every clip copied as it is stored.

#include <cstdio>
#include <memory>
#include <string>

#include "cli/commands.hpp"

namespace qlift::cli {

RegisteredCommand add_repack_command(CLI::App& app) {
    struct RepackArgs {
        std::string in, out;
        bool force = false;
    };
    auto a = std::make_shared<RepackArgs>();
    auto* cmd = app.add_subcommand("repack",
                                   "Copy an archive into one self-contained file: the clips of a sharded archive\n"
                                   "(written under mpirun: external links into OUT.shards/) copied in, as stored");
    cmd->add_option("IN", a->in, "Input archive (sharded or not)")->required();
    cmd->add_option("OUT", a->out, "Output archive: one file, no links to other files")->required();
    cmd->add_flag("--force", a->force, "Overwrite OUT if it exists");
    cmd->footer("Compressed clips stay compressed, and every dataset is copied bit for bit.\n\n"
                "Example:\n  mpirun -np 4 qlift denoise motions.h5 clean.h5   # clean.h5 + clean.h5.shards/\n"
                "  qlift repack clean.h5 clean-one.h5");
    return registered(cmd, a, [](const RepackArgs& r) {
        const std::size_t clips = repack_archive(r.in, r.out, r.force);
        std::printf("repacked %zu clip%s into %s\n", clips, clips == 1 ? "" : "s", r.out.c_str());
    });
}

}  // namespace qlift::cli
