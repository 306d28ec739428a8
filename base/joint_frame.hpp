#pragma once
// Which rotations of a joint recognition features describe (engine/analysis/features.hpp). Public
// (engine/api/qlift.hpp uses it).

namespace qlift {

/// A joint's own rotation (relative to its parent, as stored), the rotation relative to the root
/// (the product of the chain from below the root down to the joint: the limb's orientation in the
/// body's frame, whatever the parents do), or both.
enum class JointFrame { local, root, both };

}  // namespace qlift
