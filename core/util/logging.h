// Logging for every binary: spdlog to stderr, one line per event. "text": time, level, then
// the message (key=value pairs: event=..., job=..., task=...). "json": one JSON object per
// line {"time", "level", "component", "msg"} with the message escaped, for log collectors.
#pragma once

#include <string>

namespace rad {

// `format` is "text" or "json"; anything else is treated as "text".
void SetupLogging(const std::string& component, const std::string& format);

// The JSON string escaping used by the json format (quotes, backslash, control characters).
std::string JsonEscape(const std::string& s);

}  // namespace rad
