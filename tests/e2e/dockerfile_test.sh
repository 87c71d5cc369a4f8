#!/usr/bin/env bash
# The container image (Dockerfile), checked without Docker (CI machines have no Docker daemon): every
# shared library the two binaries load comes from a package the runtime stage installs (or from the
# debian:bookworm-slim base: libc6, libgcc-s1, libstdc++6, which apt itself needs), every package named
# there exists in Debian, and the image runs as a non-root user with a health check on /healthz and a
# bearer token (the default one, beside the database in the volume);
# .dockerignore keeps host build trees and databases out of the build context.
# Usage: dockerfile_test.sh TENSEGRITYD TENSEGRITY E2E_JSON
source "$(dirname "$0")/common.sh"
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
DOCKERFILE="$ROOT/Dockerfile"
BASE_IMAGE_PACKAGES="libc6 libgcc-s1 libstdc++6"

# The runtime stage: everything after the last FROM.
RUNTIME=$(awk '/^FROM /{stage=""} {stage = stage $0 "\n"} END {printf "%s", stage}' "$DOCKERFILE")
grep -q '^FROM debian:bookworm-slim' <<<"$RUNTIME" || fail "the runtime stage is not debian:bookworm-slim"
# The packages of its apt-get install line(s): words after --no-install-recommends up to the next &&.
RUNTIME_PACKAGES=$(tr '\\\n' '  ' <<<"$RUNTIME" | grep -o 'no-install-recommends[^&]*' |
  sed 's/no-install-recommends//' | tr -s ' ' '\n' | sed '/^$/d' | sort -u)
[[ -n "$RUNTIME_PACKAGES" ]] || fail "no apt-get install in the runtime stage"

# The package that owns a shared library path (usrmerge: try the path as given and as resolved).
owner() {
  local path=$1 real
  real=$(realpath "$path")
  for p in "$path" "$real" "${path#/usr}" "/usr${path}" "${real#/usr}" "/usr${real}"; do
    if dpkg -S "$p" 2>/dev/null | head -n1 | cut -d: -f1; then return 0; fi
  done
  return 1
}

checked=0
for binary in "$TENSEGRITYD" "$TENSEGRITY"; do
  while read -r library; do
    package=$(owner "$library") || fail "$(basename "$binary") loads $library, which no Debian package owns"
    if ! grep -qx "$package" <<<"$RUNTIME_PACKAGES" && ! grep -qw "$package" <<<"$BASE_IMAGE_PACKAGES"; then
      fail "$(basename "$binary") loads $library from $package, which the runtime stage does not install"
    fi
    checked=$((checked + 1))
  done < <(ldd "$binary" | awk '/=> \// {print $3}')
done
((checked > 5)) || fail "ldd listed only $checked libraries"

# Every runtime package exists in the archive (a typo would break the image build).
for package in $RUNTIME_PACKAGES; do
  apt-cache show "$package" >/dev/null 2>&1 || fail "the runtime stage installs $package, unknown to apt"
done

grep -Eq '^USER +[a-z]' <<<"$RUNTIME" || fail "the image does not switch to a non-root user"
grep -q 'useradd .*--uid 10001' <<<"$RUNTIME" || fail "no uid-10001 system user"
grep -q '^HEALTHCHECK .*' <<<"$RUNTIME" && grep -q '/healthz' <<<"$RUNTIME" || fail "no HEALTHCHECK on /healthz"
# The entry point listens with a token: the default one, kept beside the database in the volume.
ENTRY=$(grep '^ENTRYPOINT' <<<"$RUNTIME") || fail "no ENTRYPOINT"
grep -Eq -- '--no-token|--insecure' <<<"$ENTRY" && fail "the entry point listens without a token: $ENTRY"
grep -q '"--db", "/data/' <<<"$ENTRY" && grep -q '^VOLUME /data' <<<"$RUNTIME" ||
  fail "the database (and so its default token) is not in the volume /data: $ENTRY"
for pattern in build/ data/ '*.db'; do
  grep -qxF "$pattern" "$ROOT/.dockerignore" || fail ".dockerignore lacks $pattern"
done
echo "PASS: Dockerfile runtime stage covers $checked library loads; $(wc -w <<<"$RUNTIME_PACKAGES") packages exist"
