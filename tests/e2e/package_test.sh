#!/usr/bin/env bash
# The packages (docs/install.md), made by cpack from this build tree. The tarball, unpacked by an
# unprivileged user (nobody) into a root that holds nothing but the C and C++ runtimes (libc6, libstdc++6,
# libgcc-s1: every Debian 12 has them), runs there as that user: the bundled daemon, with its database in
# the user's folder, runs a job that the bundled CLI submits and waits for, and the CLI's local
# re-evaluation of the best gives the daemon's distance. Its binaries find lib/ by RUNPATH $ORIGIN/../lib,
# and ldd resolves nothing outside the prefix but those runtimes. The .deb bundles no library and depends
# on the package of every library its binaries need.
# Usage: package_test.sh TENSEGRITYD TENSEGRITY E2E_JSON CPACK CPACK_CONFIG
source "$(dirname "$0")/common.sh"
CPACK=${4:?path of cpack}
CPACK_CONFIG=${5:?path of the build tree CPackConfig.cmake}
BASE_PACKAGES="libc6 libstdc++6 libgcc-s1"
VERSION=$(head -n 1 "$(dirname "$0")/../../clients/python/tensegrity_client/VERSION")
[[ -n "$VERSION" ]] || fail "no version in clients/python/tensegrity_client/VERSION"
TOP="tensegrityd-$VERSION-Linux-$(uname -m)"

# Both packages, in a folder of the test's own (the build tree's packages/ is left alone).
"$CPACK" --config "$CPACK_CONFIG" -B "$WORK/packages" >"$WORK/cpack.log" 2>&1 ||
  { tail -n 30 "$WORK/cpack.log" >&2; fail "cpack failed"; }
TARBALL="$WORK/packages/$TOP.tar.gz"
DEB="$WORK/packages/tensegrityd_${VERSION}_$(dpkg --print-architecture).deb"
[[ -f "$TARBALL" ]] || fail "cpack made no $(basename "$TARBALL"): $(ls "$WORK/packages")"
[[ -f "$DEB" ]] || fail "cpack made no $(basename "$DEB"): $(ls "$WORK/packages")"
[[ "$(tar -tzf "$TARBALL" | cut -d/ -f1 | sort -u)" == "$TOP" ]] || fail "the tarball's entries are not all under $TOP/"

# The root: the shared libraries of the base packages, a /tmp, and a home folder the user owns. As root
# (CI), the programs run in it (chroot) as nobody (uid and gid 65534); otherwise as the user running the
# test, on this machine's own root.
ROOT="$WORK/root"
mkdir "$ROOT"
chmod 755 "$WORK"  # mktemp -d made it 0700: nobody must reach the root below it
BASE_LIBRARIES=$(dpkg -L $BASE_PACKAGES | grep -E '^(/usr)?/lib[^/]*(/[^/]*-linux-gnu)?/[^/]*\.so[.0-9]*$')
while read -r file; do
  if [[ -e "$file" ]]; then cp -L --parents "$file" "$ROOT/"; fi
done <<<"$BASE_LIBRARIES"
install -d -m 1777 "$ROOT/tmp"
install -d "$ROOT/home/user"
if ((EUID == 0)); then
  chown 65534:65534 "$ROOT/home/user"
  AS_USER=(setpriv --reuid=65534 --regid=65534 --clear-groups)
else
  AS_USER=()
fi
# The user unpacks the tarball in their home folder.
${AS_USER[@]+"${AS_USER[@]}"} tar -xzf "$TARBALL" -C "$ROOT/home/user" || fail "the user could not unpack the tarball"
PREFIX="$ROOT/home/user/$TOP"
install -d "$ROOT/home/user/data"
if ((EUID == 0)); then chown 65534:65534 "$ROOT/home/user/data"; fi
for file in bin/tensegrityd bin/tensegrity share/doc/tensegrityd/README.md share/doc/tensegrityd/docs/install.md \
  share/doc/tensegrityd/examples/quick_centralized.json; do
  [[ -f "$PREFIX/$file" ]] || fail "the tarball has no $file"
done

# The binaries' run path is lib/ beside bin/; each bundled library's is its own folder (for the libraries
# it needs in turn: the binaries' RUNPATH serves only their direct dependencies).
runpath() { readelf -d "$1" | sed -n 's/.*(RUNPATH).*\[\(.*\)\]$/\1/p'; }
for binary in tensegrityd tensegrity; do
  [[ "$(runpath "$PREFIX/bin/$binary")" == '$ORIGIN/../lib' ]] ||
    fail "bin/$binary has RUNPATH '$(runpath "$PREFIX/bin/$binary")', not \$ORIGIN/../lib"
done
bundled=0
for library in "$PREFIX"/lib/*.so*; do
  [[ -L "$library" ]] && continue
  [[ "$(runpath "$library")" == '$ORIGIN' ]] || fail "lib/$(basename "$library") has RUNPATH '$(runpath "$library")'"
  bundled=$((bundled + 1))
done
# Every library the binaries load, transitively, is in lib/ or a base package's (which lib/ leaves out).
BASE_NAMES=$(xargs -n1 basename <<<"$BASE_LIBRARIES" | sort -u)
loads=0
for binary in tensegrityd tensegrity; do
  ! ldd "$PREFIX/bin/$binary" | grep 'not found' || fail "bin/$binary: a library is not found"
  while read -r name path; do
    path=$(realpath -s "$path")  # bin/../lib/NAME is lib/NAME
    if [[ "$path" != "$PREFIX/lib/"* ]]; then
      grep -qxF "$(basename "$path")" <<<"$BASE_NAMES" || fail "bin/$binary loads $name from $path, outside the prefix"
    fi
    loads=$((loads + 1))
  done < <(ldd "$PREFIX/bin/$binary" | awk '$2 == "=>" && $3 ~ /^\// {print $1, $3}')
done
for name in $BASE_NAMES; do
  [[ ! -e "$PREFIX/lib/$name" ]] || fail "lib/ bundles $name, a base package's library"
done
((bundled > 10)) || fail "lib/ holds only $bundled libraries"

# in_root PROGRAM ARGS...: runs PROGRAM as the user, in $ROOT when root, with an empty environment;
# arguments that are paths below $ROOT are given as the program sees them. It execs: call it in a
# subshell (&, $(...)). Without /proc in the root, the loader cannot find where the program is (its
# $ORIGIN), so the root's loader is named (PT_INTERP) and given the program's path.
LOADER=$(readelf -l "$PREFIX/bin/tensegrityd" | sed -n 's/.*interpreter: \(.*\)]$/\1/p')
in_root() {
  local args=() arg
  if ((EUID == 0)); then
    for arg in "$@"; do args+=("${arg/#"$ROOT"/}"); done
    exec env -i HOME=/home/user "$(command -v chroot)" --userspec=65534:65534 --groups=65534 "$ROOT" "$LOADER" \
      "${args[@]}"
  fi
  exec env -i HOME="$ROOT/home/user" "$@"
}

# The bundled daemon, with its database (and so its default token, made at this first start) in the
# user's folder.
DB="$ROOT/home/user/data/tensegrity.db"
DAEMON_LAUNCHER=(in_root)
TENSEGRITYD="$PREFIX/bin/tensegrityd"
start_daemon
if ((EUID == 0)); then
  [[ "$(awk '/^Uid:/ {print $2 $3 $4 $5}' "/proc/$DAEMON_PID/status")" == 65534655346553465534 ]] ||
    fail "the daemon does not run as nobody: $(grep -E '^(Uid|Gid|Groups):' "/proc/$DAEMON_PID/status")"
  [[ "$(readlink "/proc/$DAEMON_PID/root")" == "$ROOT" ]] || fail "the daemon does not run in the root"
fi
[[ "$(stat -c %a "$TOKEN_FILE")" == 600 ]] || fail "the token file is not 0600"

# cli ARGS...: the bundled CLI as the user; sets RC, OUT, ERR.
cli() {
  RC=0
  (in_root "$PREFIX/bin/tensegrity" "$@") >"$WORK/out" 2>"$WORK/err" || RC=$?
  OUT=$(cat "$WORK/out")
  ERR=$(cat "$WORK/err")
}
CLIENT=(--url "$URL" --token-file "$TOKEN_FILE")
cat >"$ROOT/home/user/job.json" <<'JSON'
{"name": "package", "algorithm": {"name": "random", "samples": 4},
 "episode": {"settle_s": 0.1, "duration_s": 0.3}, "budget": {"generations": 1}, "seed": 11}
JSON
cli submit --spec "$ROOT/home/user/job.json" "${CLIENT[@]}" --json
((RC == 0)) || fail "submit: exit $RC: $ERR"
ID=$(json /id <<<"$OUT") || fail "submit printed no id: $OUT"
cli wait "$ID" --quiet "${CLIENT[@]}"
((RC == 0)) || fail "wait: exit $RC: $OUT $ERR"
grep -q '^state: *completed' <<<"$OUT" || fail "wait did not end completed: $OUT"
req GET "/v1/jobs/$ID"
expect_status 200 "the job"
[[ "$(json /progress/generation <<<"$BODY")" == 1 ]] || fail "the job ran other than its 1 generation: $BODY"

# The best, re-evaluated by the bundled CLI on its recorded seed, gives the distance the daemon reported.
cli best "$ID" "${CLIENT[@]}"
((RC == 0)) || fail "best: exit $RC: $ERR"
printf '%s\n' "$OUT" >"$ROOT/home/user/best.json"
fitness=$(json /fitness_m <<<"$OUT") || fail "best without fitness_m: $OUT"
seed=$(json /evaluation_seed <<<"$OUT") || fail "best without evaluation_seed: $OUT"
cli eval --policy "$ROOT/home/user/best.json" --seed "$seed"
((RC == 0)) || fail "eval: exit $RC: $ERR"
[[ "$(json /distance_m <<<"$OUT")" == "$fitness" ]] ||
  fail "the bundled CLI's eval gives $(json /distance_m <<<"$OUT") m, the daemon reported $fitness m"
stop_daemon

# The .deb: its metadata, /usr/bin and the docs, no bundled library; the binaries, unpacked, run with
# this machine's libraries, and each library they need comes from a package the .deb depends on (or that
# one provides).
ARCH=$(dpkg --print-architecture)
[[ "$(dpkg-deb -f "$DEB" Package Version Architecture | tr '\n' ' ')" == "Package: tensegrityd Version: $VERSION Architecture: $ARCH " ]] ||
  fail "the .deb's control: $(dpkg-deb -f "$DEB" Package Version Architecture)"
DEPENDS=$(dpkg-deb -f "$DEB" Depends | tr ',' '\n' | sed 's/(.*)//; s/|.*//; s/ //g' | sed '/^$/d')
CONTENTS=$(dpkg-deb -c "$DEB" | awk '{print $NF}')
for file in ./usr/bin/tensegrityd ./usr/bin/tensegrity ./usr/share/doc/tensegrityd/README.md \
  ./usr/share/doc/tensegrityd/docs/install.md; do
  grep -qxF "$file" <<<"$CONTENTS" || fail "the .deb has no $file"
done
! grep -E '\.so(\.|$)' <<<"$CONTENTS" || fail "the .deb bundles libraries"
dpkg -x "$DEB" "$WORK/deb"
[[ "$("$WORK/deb/usr/bin/tensegrity" --version)" == "tensegrity $VERSION" ]] || fail "the .deb's tensegrity --version"
owner() {
  local real
  real=$(realpath "$1")
  dpkg -S "$real" 2>/dev/null || dpkg -S "${real#/usr}" 2>/dev/null || dpkg -S "/usr$real" 2>/dev/null
}
# needed_paths BINARY: where the libraries BINARY itself needs (DT_NEEDED) resolve; those they need in
# turn come with their packages' own dependencies.
needed_paths() {
  local resolved
  resolved=$(ldd "$1")
  readelf -d "$1" | sed -n 's/.*(NEEDED).*\[\(.*\)\]$/\1/p' | while read -r name; do
    awk -v name="$name" '$1 == name && $2 == "=>" {print $3}' <<<"$resolved"
  done
}
checked=0
for binary in tensegrityd tensegrity; do
  while read -r library; do
    package=$(owner "$library" | head -n 1 | cut -d: -f1) || fail "$library belongs to no package"
    provides=$(dpkg-query -W -f='${Provides}' "$package" | tr ',' '\n' | sed 's/(.*)//; s/ //g')
    named=0
    for name in $package $provides; do
      if grep -qxF "$name" <<<"$DEPENDS"; then named=1; fi
    done
    ((named)) || fail "the .deb's $binary loads $library of $package, which Depends does not name: $DEPENDS"
    checked=$((checked + 1))
  done < <(needed_paths "$WORK/deb/usr/bin/$binary")
done

echo "PASS: $(basename "$TARBALL") ($(du -k "$TARBALL" | cut -f1) kB, $bundled libraries, $loads loads checked)" \
  "ran a job as $( ((EUID == 0)) && echo "nobody in a root of $BASE_PACKAGES only" || id -un);" \
  "$(basename "$DEB") ($(du -k "$DEB" | cut -f1) kB) depends on $(wc -l <<<"$DEPENDS") packages covering $checked loads"
