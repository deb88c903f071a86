// frame_dump.h: one multi-layer EXR with every image of a frame's pipeline
// (docs/frame-dump.md), written by `afterglow dump` and the viewer's F9.
#pragma once

#include <string>

#include "render/renderer.h"

namespace ag::cli {

void write_frame_dump(const std::string& path, const FrameImages& img);

}  // namespace ag::cli
