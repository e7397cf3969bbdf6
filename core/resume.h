// What a resumed run does to the files of the run it continues: drop the
// scalars logged after the checkpoint it resumes from (so the log has no
// duplicates), and keep only the newest checkpoints.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace mvrl {

// Rewrites `file` (atomically) without the rows whose step is > `step`; a
// missing file is left missing.
void truncate_scalars(const std::string& file, int64_t step);

// Deletes all but the `keep` newest "<dir>/ckpt_<N>.pt" (by N).
void keep_last_checkpoints(const std::string& dir, size_t keep);

}  // namespace mvrl
