# tensegrityd in two stages: build with the full toolchain, run with the runtime libraries only.
#   docker build --build-arg REVISION=$(git rev-parse --short=12 HEAD) -t tensegrityd .
#   docker run ... (README.md, "Docker": a volume for /data, which also keeps the bearer token)
# The base images are pinned by digest: Debian's dated snapshot tags of 2026-11-23, the digests of their
# multi-platform indexes as docker-library/repo-info records them (repos/debian/remote/bookworm-20261123.md
# and bookworm-20261123-slim.md). With a tag and a digest, Docker pulls the digest; the tag says what it is.
# To move to a newer snapshot, or to check these where Docker runs (docs/operations.md, "Container image"):
#   docker buildx imagetools inspect debian:bookworm-YYYYMMDD       (the "Digest:" line of the index)
ARG BUILD_IMAGE=debian:bookworm-20261123@sha256:1d04200c2ece1d4d75a2a6f8e11ebce7d86a2ae28b34bb2c9cbb3ee9f4953e75
ARG RUNTIME_IMAGE=debian:bookworm-20261123-slim@sha256:e67eeead736ff7bbe258ef088bff683635c561b1fcfefad0806c1df4ab49ce0e

FROM ${BUILD_IMAGE} AS build
# The git commit of tensegrity_build_info (/metrics): the build context has no .git (.dockerignore).
ARG REVISION=unknown
WORKDIR /src
COPY .ci/install-deps .ci/install-deps
# The dashboard's npm packages too (server/web: embedded in tensegrityd at build time).
COPY server/web/package.json server/web/package-lock.json server/web/
RUN bash .ci/install-deps --build && rm -rf /var/lib/apt/lists/*
COPY . .
# Warnings are not errors here: a newer compiler's new warning must not break a user's image build.
RUN cmake --preset release -DTENSEGRITY_WERROR=OFF -DTENSEGRITY_BUILD_TESTS=OFF \
      -DTENSEGRITY_GIT_COMMIT="${REVISION}" \
    && cmake --build --preset release \
    && install -d /out \
    && install -m 755 -s build/release/server/tensegrityd build/release/clients/tensegrity /out/

FROM ${RUNTIME_IMAGE}
ARG REVISION=unknown
# CMakeLists.txt's project VERSION (tests/e2e/dockerfile_test.sh keeps them equal).
ARG VERSION=0.1.0
# Where the source lives (the repository's URL), for the source label: give it with --build-arg.
ARG SOURCE=
# OCI image annotations (https://github.com/opencontainers/image-spec/blob/main/annotations.md).
LABEL org.opencontainers.image.title="tensegrityd" \
      org.opencontainers.image.description="Evolves controllers for six-rod tensegrity robots in Bullet, over an HTTP API with a web dashboard" \
      org.opencontainers.image.version="${VERSION}" \
      org.opencontainers.image.revision="${REVISION}" \
      org.opencontainers.image.source="${SOURCE}" \
      org.opencontainers.image.base.name="${RUNTIME_IMAGE}"
# The shared libraries the two binaries load (ldd, then dpkg -S), by Debian package: Bullet (double
# precision), NLopt, SQLite, spdlog, fmt, cpp-httplib and what it is built with (OpenSSL, zlib, Brotli),
# Open MPI's library and what it loads (libevent, hwloc, udev: tensegrityd links MPI, docs/mpi.md; the
# container runs the single-process daemon, mpirun is not in it); curl for the health check.
RUN apt-get update \
    && apt-get install -y --no-install-recommends \
         libbullet3.24 libnlopt0 libsqlite3-0 libspdlog1.10 libfmt9 libcpp-httplib0.11 \
         libssl3 zlib1g libbrotli1 \
         libopenmpi3 libevent-core-2.1-7 libevent-pthreads-2.1-7 libhwloc15 libudev1 curl \
    && rm -rf /var/lib/apt/lists/*
RUN useradd --system --uid 10001 --user-group --home-dir /data --no-create-home tensegrity \
    && install -d -o tensegrity -g tensegrity -m 750 /data
COPY --from=build /out/tensegrityd /out/tensegrity /usr/local/bin/
USER tensegrity
WORKDIR /data
VOLUME /data
EXPOSE 8080
# /healthz needs no token. It answers 200 while the daemon serves, "degraded" included (the database
# cannot be written, an MPI rank is silent): the check fails unless the status is "ok".
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/healthz | grep -q '"status":"ok"' || exit 1
# A non-loopback --listen needs a token (docs/http.md): the default one, made at the first start beside
# the database in the volume (/data/tensegrity.token, 0600, and /data/tensegrity.header for curl), and
# reused after. Give --token-file FILE after the image name to use a token of your own instead.
ENTRYPOINT ["tensegrityd", "--db", "/data/tensegrity.db", "--listen", "0.0.0.0:8080"]
