// The dashboard's files (server/web, docs/dashboard.md), embedded in the daemon at build time by
// server/web/embed.cmake: the daemon serves these and never reads the file system for them.
#pragma once

#include <span>
#include <string_view>

namespace server {

struct WebAsset {
  std::string_view name;          // as under /assets/, e.g. "app.js"; "index.html" is served at /
  std::string_view content_type;  // e.g. "text/javascript; charset=utf-8"
  std::string_view etag;          // a strong ETag, quoted
  std::string_view data;
  std::string_view gzip;  // the same bytes gzip-compressed (Content-Encoding: gzip)
};

// Every embedded file (generated).
std::span<const WebAsset> WebAssets();

// The embedded file `name`, or null when there is none (names are compared exactly: no paths).
const WebAsset* FindWebAsset(std::string_view name);

}  // namespace server
