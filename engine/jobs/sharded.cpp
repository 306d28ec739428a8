#include "engine/jobs/sharded.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <exception>
#include <system_error>

#include "base/errors.hpp"
#include "base/quote.hpp"
#include "io/archive.hpp"
#include "io/atomic_file.hpp"
#include "io/interrupt.hpp"
#include "io/sharded_archive.hpp"

namespace qlift::jobs {

namespace fs = std::filesystem;

namespace {

// An error's line for the other ranks, the options it names kept as "\x01<n>\x02" (so that each
// front end still names them its own way: phrase_of).
std::string option_marker(Option o) {
    std::string m(1, '\x01');
    m += std::to_string(int(o));
    m += '\x02';
    return m;
}

std::string line_of(const std::exception_ptr& e) {
    try {
        std::rethrow_exception(e);
    } catch (const OptionError& x) {
        return x.phrased_with(option_marker);
    } catch (const OptionHint& x) {
        return x.line.phrased(option_marker);
    } catch (const std::bad_alloc&) {
        return "out of memory";
    } catch (const std::exception& x) {
        return x.what();
    } catch (...) {
        return "unknown error";
    }
}

Phrase phrase_of(const std::string& line) {
    Phrase p;
    std::size_t at = 0;
    while (at < line.size()) {
        const std::size_t open = line.find('\x01', at);
        const std::size_t close = open == std::string::npos ? open : line.find('\x02', open);
        if (close == std::string::npos) {
            p.add(line.substr(at));
            break;
        }
        if (open > at) p.add(line.substr(at, open - at));
        p.add(Option(std::stoi(line.substr(open + 1, close - open - 1))));
        at = close + 1;
    }
    return p;
}

// A name no other run beside `out` takes: ".<name><suffix>-<pid>-<n>".
fs::path unique_beside(const fs::path& out, const char* suffix) {
    static std::atomic<unsigned> counter{0};
    std::string name = ".";
    name += out.filename().string();
    name += suffix;
    name += '-';
    name += std::to_string(::getpid());
    name += '-';
    name += std::to_string(counter++);
    return out.parent_path() / name;
}

void remove_quietly(const fs::path& p) noexcept {
    std::error_code ec;
    fs::remove_all(p, ec);
}

}  // namespace

void agree(const World& world, const std::function<void()>& work, bool root_only) {
    std::exception_ptr mine;
    try {
        work();
    } catch (...) {
        mine = std::current_exception();
    }
    if (world.size <= 1) {
        if (mine) std::rethrow_exception(mine);
        return;
    }
    if (max_over_ranks(mine ? 1 : 0) == 0) return;
    std::string status(1, mine ? '1' : '0');  // and the line, after the status
    if (mine) status.append(line_of(mine));
    const std::vector<std::string> lines = gather_all(status);
    int first = -1;
    bool all_same = true;
    for (int r = 0; r < int(lines.size()); ++r) {
        if (lines[std::size_t(r)][0] != '1') {
            all_same = false;
            continue;
        }
        if (first < 0) first = r;
        else if (lines[std::size_t(r)] != lines[std::size_t(first)]) all_same = false;
    }
    if ((all_same || root_only) && mine) std::rethrow_exception(mine);
    if (root_only) throw Hinted<FileError>(phrase_of(lines[std::size_t(first)].substr(1)));
    std::string line = "rank ";
    line += std::to_string(first);
    line += " of ";
    line += std::to_string(world.size);
    line += ": ";
    throw Hinted<FileError>(Phrase(line).add(phrase_of(lines[std::size_t(first)].substr(1))));
}

// ---- ShardedArchive -------------------------------------------------------------------------

ShardedArchive::ShardedArchive(const World& world, fs::path out, bool overwrite)
    : world_(world), out_(std::move(out)), overwrite_(overwrite) {
    std::string staging;
    agree(world_, [&] {
        if (world_.rank != 0) return;
        const fs::path shards = io::shards_folder(out_);
        std::error_code ec;
        if (!overwrite_ && fs::exists(fs::symlink_status(out_, ec))) throw OutputExists(out_, true);
        if (!overwrite_ && fs::exists(fs::symlink_status(shards, ec))) throw OutputExists(shards, true);
        if (fs::exists(shards, ec) && !fs::is_directory(shards, ec))
            throw OutputExists(shards, false, "not a folder of shards");
        // Checks OUT as every archive output does (never a file that is not a qlift archive) and
        // holds the linking archive's temporary until commit().
        linking_ = std::make_unique<io::ArchiveWriter>(out_, overwrite_);
        const fs::path s = unique_beside(out_, ".shards.tmp");
        io::register_temporary_folder(s, shards);
        if (!fs::create_directory(s, ec) || ec)
            throw FileError(escaped(s.string()) + ": cannot create the staging folder of the shards (" +
                            (ec ? ec.message() : std::string("it exists")) + ")");
        staging = s.string();
    }, true);
    staging_ = broadcast_from_root(staging);
    if (world_.rank != 0) io::register_temporary_folder(staging_, io::shards_folder(out_));
}

ShardedArchive::~ShardedArchive() {
    if (committed_) return;
    std::error_code ec;
    fs::remove(shard(), ec);
    if (world_.rank == 0) {
        linking_.reset();  // its temporary removed
        remove_quietly(staging_);
    }
    io::unregister_temporary(staging_);
}

fs::path ShardedArchive::shard() const { return staging_ / (std::to_string(world_.rank) + ".h5"); }

void ShardedArchive::commit() {
    agree(world_, [&] {
        if (world_.rank != 0) return;
        for (int r = 0; r < world_.size; ++r) {
            const fs::path s = staging_ / (std::to_string(r) + ".h5");
            if (fs::exists(s)) io::link_shard(*linking_, s, io::shard_link_name(out_, r));
        }
        const fs::path shards = io::shards_folder(out_);
        std::error_code ec;
        fs::path old;
        if (fs::exists(fs::symlink_status(shards, ec))) {
            old = unique_beside(out_, ".shards.old");
            fs::rename(shards, old, ec);
            if (ec) throw FileError(escaped(shards.string()) + ": cannot move the previous shards aside (" + ec.message() + ")");
        }
        fs::rename(staging_, shards, ec);
        if (ec) {
            if (!old.empty()) fs::rename(old, shards, ec);
            throw FileError(escaped(shards.string()) + ": cannot put the shards in place (" + ec.message() + ")");
        }
        io::unregister_temporary(staging_);
        io::register_temporary_folder(shards, shards);  // until OUT links to it
        try {
            linking_->commit();
        } catch (...) {
            std::error_code e2;
            fs::rename(shards, staging_, e2);
            if (!old.empty()) fs::rename(old, shards, e2);
            io::unregister_temporary(shards);
            io::register_temporary_folder(staging_, shards);
            throw;
        }
        io::unregister_temporary(shards);
        committed_ = true;
        if (!old.empty()) remove_quietly(old);
    }, true);
    committed_ = true;
    io::unregister_temporary(staging_);
}

// ---- ShardedFolder --------------------------------------------------------------------------

struct ShardedFolder::Impl {
    World world;
    fs::path out_dir, staging;
    std::unique_ptr<io::AtomicFolder> folder;  // rank 0
    bool committed = false;
    fs::path part(int rank) const { return staging / (".rank-" + std::to_string(rank)); }
};

ShardedFolder::ShardedFolder(const World& world, fs::path out_dir, bool overwrite) : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.world = world;
    m.out_dir = std::move(out_dir);
    std::string staging;
    agree(world, [&] {
        if (world.rank != 0) return;
        m.folder = std::make_unique<io::AtomicFolder>(m.out_dir, overwrite);
        staging = m.folder->staging().string();
    }, true);
    m.staging = broadcast_from_root(staging);
}

ShardedFolder::~ShardedFolder() {
    Impl& m = *impl_;
    if (m.committed) return;
    remove_quietly(m.part(m.world.rank));
    if (m.world.rank == 0) {
        for (int r = 0; r < m.world.size; ++r) remove_quietly(m.part(r));
        m.folder.reset();  // removes the staging folder and its files
    }
}

fs::path ShardedFolder::part() const { return impl_->part(impl_->world.rank); }

void ShardedFolder::commit() {
    Impl& m = *impl_;
    agree(m.world, [&] {
        if (m.world.rank != 0) return;
        for (int r = 0; r < m.world.size; ++r) {
            const fs::path p = m.part(r);
            std::error_code ec;
            if (!fs::exists(p, ec)) continue;
            for (const fs::directory_entry& e : fs::directory_iterator(p)) {
                fs::rename(e.path(), m.staging / e.path().filename(), ec);
                if (ec) throw FileError(escaped(e.path().string()) + ": cannot gather it into the output (" + ec.message() + ")");
            }
            fs::remove(p, ec);
        }
        m.folder->commit();
    }, true);
    m.committed = true;
}

}  // namespace qlift::jobs
