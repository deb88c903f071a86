// loader.h: reads and validates a JSON scene (docs/scene-format.md). Every
// error message is made here and thrown as an InputError: "FILE: FIELD: what is
// wrong", or "FILE:LINE:COL: malformed JSON: ..." for syntax errors.
#pragma once

#include <string>

#include "scene/scene.h"

namespace ag {

Scene load_scene(const std::string& path);
Scene parse_scene(const std::string& text, const std::string& path_for_messages);

}  // namespace ag
