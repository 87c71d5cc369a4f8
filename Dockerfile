FROM debian:bookworm
WORKDIR /src
COPY .ci/install-deps .ci/install-deps
RUN bash .ci/install-deps && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake --preset release -DTENSEGRITY_BUILD_TESTS=OFF && cmake --build --preset release \
    && install -m 755 build/release/server/tensegrityd build/release/clients/tensegrity /usr/local/bin/
VOLUME /data
EXPOSE 8080
# A non-loopback --listen needs a token (docs/http.md): mount one at /run/secrets/tensegrity-token.
ENTRYPOINT ["tensegrityd", "--db", "/data/tensegrity.db", "--listen", "0.0.0.0:8080", \
            "--token-file", "/run/secrets/tensegrity-token"]
