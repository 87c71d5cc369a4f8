#!/usr/bin/env bash
# The container image (Dockerfile), checked without Docker (CI machines have no Docker daemon): every
# shared library the two binaries load comes from a package the runtime stage installs (or from the
# debian:bookworm-slim base: libc6, libgcc-s1, libstdc++6, which apt itself needs), every package named
# there exists in Debian, and the image runs as a non-root user with a health check on /healthz and a
# bearer token (the default one, beside the database in the volume);
# .dockerignore keeps host build trees and databases out of the build context. The base images are
# debian:bookworm and debian:bookworm-slim of one dated snapshot, each pinned by digest (build arguments
# that a user may override); the OCI labels
# are there (the version CMake's); and the health check's own command, run against a real daemon,
# succeeds while /healthz is ok and fails while it is degraded (store writes failing) and when the
# daemon is gone. The build stage installs only what the build needs (install-deps --build), and that is
# enough for every system header the build includes.
# Usage: dockerfile_test.sh TENSEGRITYD TENSEGRITY E2E_JSON
source "$(dirname "$0")/common.sh"
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
DOCKERFILE="$ROOT/Dockerfile"
BASE_IMAGE_PACKAGES="libc6 libgcc-s1 libstdc++6"

# The runtime stage: everything after the last FROM.
RUNTIME=$(awk '/^FROM /{stage=""} {stage = stage $0 "\n"} END {printf "%s", stage}' "$DOCKERFILE")
# The base images: FROM ${ARG} with the ARG's default declared before the first FROM, a tag or a digest.
base_of() {  # base_of FROM-LINE: the image it names, its ${ARG} resolved
  local image=${1#FROM } name
  image=${image%% *}
  if [[ $image =~ ^\$\{([A-Z_]+)\}$ ]]; then
    name=${BASH_REMATCH[1]}
    image=$(sed -n "0,/^FROM /s/^ARG $name=\(.*\)$/\1/p" "$DOCKERFILE")
  fi
  echo "$image"
}
BUILD_BASE=$(base_of "$(grep -m1 '^FROM ' "$DOCKERFILE")")
RUNTIME_BASE=$(base_of "$(grep '^FROM ' <<<"$RUNTIME")")
[[ $BUILD_BASE =~ ^debian:bookworm(-([0-9]{8}))?@sha256:[0-9a-f]{64}$ ]] ||
  fail "the build stage is not debian:bookworm pinned by digest: $BUILD_BASE"
BUILD_SNAPSHOT=${BASH_REMATCH[2]}
[[ $RUNTIME_BASE =~ ^debian:bookworm(-([0-9]{8}))?-slim@sha256:[0-9a-f]{64}$ ]] ||
  fail "the runtime stage is not debian:bookworm-slim pinned by digest: $RUNTIME_BASE"
[[ ${BASH_REMATCH[2]} == "$BUILD_SNAPSHOT" ]] ||
  fail "the two stages are of different snapshots: $BUILD_BASE, $RUNTIME_BASE"
[[ ${BUILD_BASE#*@} != "${RUNTIME_BASE#*@}" ]] || fail "the two stages have one digest: $BUILD_BASE"
# OCI labels; the version is CMake's project version, the revision also reaches tensegrity_build_info.
VERSION=$(head -n 1 "$ROOT/clients/python/tensegrity_client/VERSION")
grep -q "^ARG VERSION=$VERSION\$" <<<"$RUNTIME" || fail "the image's VERSION is not CMakeLists.txt's $VERSION"
for label in title description version revision source; do
  grep -q "org\.opencontainers\.image\.$label=\"[^\"]*\"" <<<"$RUNTIME" || fail "no OCI label image.$label"
done
grep -q 'org.opencontainers.image.revision="${REVISION}"' <<<"$RUNTIME" || fail "the revision label is not the REVISION argument"
grep -q -- '-DTENSEGRITY_GIT_COMMIT="${REVISION}"' "$DOCKERFILE" || fail "the build does not pass REVISION to CMake"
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
# The build stage installs only the build's packages (.ci/install-deps --build), and they suffice: every
# system header that the daemon's and the CLI's objects were compiled against here (ninja's dependency
# log of this build, the test objects left out) belongs to one of them or to a package they depend on.
grep -q '^RUN bash .ci/install-deps --build ' "$DOCKERFILE" || fail "the build stage does not install-deps --build"
BUILD_DIR=$(cd "$(dirname "$TENSEGRITYD")/../.." && pwd)
[[ -f "$BUILD_DIR/build.ninja" ]] || BUILD_DIR=$(cd "$(dirname "$TENSEGRITYD")/.." && pwd)
mapfile -t BUILD_ONLY < <(bash "$ROOT/.ci/install-deps" --build --list)
mapfile -t EVERYTHING < <(bash "$ROOT/.ci/install-deps" --list)
((${#BUILD_ONLY[@]} < ${#EVERYTHING[@]})) || fail "--build installs as much as everything"
for p in libgtest-dev chromium slurm-wlm clang; do
  printf '%s\n' "${BUILD_ONLY[@]}" | grep -qx "$p" && fail "--build installs the test package $p"
done
HEADERS=$(ninja -C "$BUILD_DIR" -t deps | awk '/^[^ ].*: #deps/ {target = $1; next} /^    \// {print target, $1}' |
  grep -v '^tests/' | awk '$2 ~ /^\/usr\// {print $2}' | sort -u)
(($(wc -l <<<"$HEADERS") > 100)) || fail "ninja's log lists only $(wc -l <<<"$HEADERS") system headers in $BUILD_DIR"
HEADER_PACKAGES=$(xargs dpkg -S <<<"$HEADERS" 2>/dev/null | cut -d: -f1 | tr ', ' '\n\n' | sed '/^$/d' | sort -u)
CLOSURE=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks --no-replaces \
  --no-enhances "${BUILD_ONLY[@]}" 2>/dev/null | grep -v '^ ' | sed 's/:amd64$//' | sort -u)
for package in $HEADER_PACKAGES; do
  grep -qx "${package%:*}" <<<"$CLOSURE" || fail "the build includes headers of $package, which --build does not install"
done
echo "dockerfile: the build's $(wc -l <<<"$HEADERS") system headers come from $(wc -w <<<"$HEADER_PACKAGES") packages, all within --build's ${#BUILD_ONLY[@]} (of ${#EVERYTHING[@]})"

# The health check's command (the shell form of its CMD), run here against a real daemon on its port.
CHECK=$(tr '\\\n' '  ' <<<"$RUNTIME" | grep -o 'HEALTHCHECK .*' | sed 's/^.* CMD //; s/ ENTRYPOINT.*//; s/ # .*//')
grep -q 'http://127.0.0.1:8080/healthz' <<<"$CHECK" || fail "the health check does not ask /healthz on 8080: $CHECK"
run_check() { sh -c "${CHECK//http:\/\/127.0.0.1:8080/$URL}" >/dev/null 2>&1; }
DB="$WORK/healthy.db"
start_daemon --no-token
run_check || fail "the health check fails on a healthy daemon: $CHECK"
stop_daemon
! run_check || fail "the health check passes with no daemon"
# Every store write from the 4th on fails (past the submission): the job's writes fail, /healthz is
# degraded (still 200).
DB="$WORK/degraded.db"
start_daemon --no-token --fault-injection 4+
req POST /v1/jobs -d '{"algorithm": {"name": "random", "samples": 2}, "episode": {"settle_s": 0.2, "duration_s": 0.5}, "budget": {"generations": 3}, "seed": 1}'
expect_status 201 "a job on a failing store"
for ((i = 0; i < 600; i++)); do
  [[ $(curl -s "$URL/healthz" | json /status) == degraded ]] && break
  sleep 0.05
done
req GET /healthz
[[ $STATUS == 200 && $(json /status <<<"$BODY") == degraded ]] || fail "no degraded /healthz: $STATUS $BODY"
! run_check || fail "the health check passes while /healthz is degraded: $CHECK"
stop_daemon

echo "PASS: Dockerfile runtime stage covers $checked library loads; $(wc -w <<<"$RUNTIME_PACKAGES") packages exist; bases $BUILD_BASE, $RUNTIME_BASE; the health check fails while degraded"
