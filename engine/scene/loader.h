// loader.h: reads and validates a JSON scene (docs/scene-format.md). Every
// error message is made here: "FILE:LINE:COL: FIELD: what is wrong", and thrown
// as an InputError.
#pragma once

#include <string>

#include "scene/scene.h"

namespace ag {

Scene load_scene(const std::string& path);
Scene parse_scene(const std::string& text, const std::string& path_for_messages);

}  // namespace ag
