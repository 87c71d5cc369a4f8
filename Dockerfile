# tensegrityd in two stages: build with the full toolchain, run with the runtime libraries only.
#   docker build -t tensegrityd .
#   docker run ... (README.md, "Docker": a volume for /data, which also keeps the bearer token)

FROM debian:bookworm AS build
WORKDIR /src
COPY .ci/install-deps .ci/install-deps
# The dashboard's npm packages too (server/web: embedded in tensegrityd at build time).
COPY server/web/package.json server/web/package-lock.json server/web/
RUN bash .ci/install-deps && rm -rf /var/lib/apt/lists/*
COPY . .
# Warnings are not errors here: a newer compiler's new warning must not break a user's image build.
RUN cmake --preset release -DTENSEGRITY_WERROR=OFF -DTENSEGRITY_BUILD_TESTS=OFF \
    && cmake --build --preset release \
    && install -d /out \
    && install -m 755 -s build/release/server/tensegrityd build/release/clients/tensegrity /out/

FROM debian:bookworm-slim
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
# /healthz needs no token; "degraded" (the database cannot be written) still answers 200.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
# A non-loopback --listen needs a token (docs/http.md): the default one, made at the first start beside
# the database in the volume (/data/tensegrity.token, 0600, and /data/tensegrity.header for curl), and
# reused after. Give --token-file FILE after the image name to use a token of your own instead.
ENTRYPOINT ["tensegrityd", "--db", "/data/tensegrity.db", "--listen", "0.0.0.0:8080"]
