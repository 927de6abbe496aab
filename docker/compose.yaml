# ARTProF: knowledge server + simulated robot bridge.
#   docker compose -f docker/compose.yaml up --build
# ROS 1 (profile "ros"): a master, the server and artprof-ros:
#   docker compose -f docker/compose.yaml --profile ros up --build rosmaster server ros
#   docker compose -f docker/compose.yaml --profile fleet up --build
#     the `fleet` profile: PostgreSQL, two server replicas sharing its knowledge log, and
#     nginx in front of them on port 8080 (docker/fleet/nginx.conf; docker/README.md).
# Paths are relative to this file: the build context ".." is the repository root.
# Not built in CI (no Docker daemon there); CI runs `docker compose config` on this file
# and hadolint on both Dockerfiles (tests/docker/test_docker_files.py).

name: artprof

# One replica of the fleet; replica-1 and replica-2 below differ only in their name.
x-replica: &replica
  image: artprof-server:latest
  profiles: [fleet]
  environment: &replica-environment
    ARTPROF_HOST: 0.0.0.0
    ARTPROF_PORT: "8000"
    ARTPROF_ONTOLOGY: '["/ontology"]'
    # Every replica holds the whole knowledge base in memory and follows the shared log.
    ARTPROF_STORE: postgres
    ARTPROF_STORE_URL: postgresql://artprof:${ARTPROF_DB_PASSWORD:-artprof}@postgres:5432/artprof
  volumes:
    - type: bind
      source: ${ONTOLOGY_DIR:-../ontology}
      target: /ontology
      read_only: true
      bind:
        create_host_path: false
  depends_on:
    postgres:
      condition: service_healthy
  healthcheck:
    test:
      - CMD
      - python
      - -c
      - "import json, urllib.request; r = urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4); raise SystemExit(0 if json.load(r).get('status') == 'ok' else 1)"
    interval: 15s
    timeout: 5s
    start_period: 30s
    retries: 3
  restart: unless-stopped

services:
  server:
    build:
      context: ..
      dockerfile: docker/server.Dockerfile
    image: artprof-server:latest
    ports:
      # Published on this machine's loopback only: the server below runs without tokens.
      - "127.0.0.1:8000:8000"
    environment:
      ARTPROF_HOST: 0.0.0.0
      ARTPROF_PORT: "8000"
      # JSON list of ontology files/folders loaded at start: the mounted folder below.
      ARTPROF_ONTOLOGY: '["/ontology"]'
      # The durable store in the named volume: what the server acknowledged survives a
      # restart of the container (set ARTPROF_STORE: memory for a throw-away run).
      ARTPROF_STORE: disk
      ARTPROF_STORE_PATH: /data
      # The server listens on every interface of its container (the bridge container
      # reaches it by name) with no token: allowed on purpose, since the port above is
      # published on loopback only. To serve other machines, publish "8000:8000", delete
      # this line and set tokens (JSON token -> read|write|admin; README "Security"):
      #   ARTPROF_TOKENS: '{"change-me-admin": "admin", "change-me-robot": "write"}'
      # and give the bridge the robot's token as ARTPROF_TOKEN.
      ARTPROF_ALLOW_OPEN_NETWORK: "true"
    volumes:
      # The ontology folder (*.owl, *.ttl, *.rdf, *.nt, rules/*.pl), read-only. Set
      # ONTOLOGY_DIR (a compose variable, relative to this file or absolute) to load your
      # own folder instead; a missing folder is an error, not an empty mount.
      - type: bind
        source: ${ONTOLOGY_DIR:-../ontology}
        target: /ontology
        read_only: true
        bind:
          create_host_path: false
      # The disk store: the SQLite file /data/artprof.sqlite3 (ARTPROF_STORE_PATH above;
      # a journal folder of an earlier version is migrated into it at the first start).
      - type: volume
        source: artprof-data
        target: /data
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - "import json, urllib.request; r = urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4); raise SystemExit(0 if json.load(r).get('status') == 'ok' else 1)"
      interval: 15s
      timeout: 5s
      start_period: 30s
      retries: 3
    restart: unless-stopped

  bridge:
    build:
      context: ..
      dockerfile: docker/bridge.Dockerfile
    image: artprof-bridge:latest
    depends_on:
      server:
        condition: service_healthy
    # Everything but the scene comes from the environment, so that
    #   docker compose -f docker/compose.yaml run --rm bridge --scene scene2
    # (which replaces the command) keeps the server and the camera call-back address.
    environment:
      ARTPROF_SERVER: http://server:8000
      # The server calls the camera back (comp_object_detect/2): listen on every
      # interface of the container, registered under the service's name.
      ARTPROF_CAMERA_LISTEN: 0.0.0.0:8090
      ARTPROF_CAMERA_URL: http://bridge:8090
      # ARTPROF_TOKEN: change-me-robot   # a write token, when the server has tokens
    command: ["--scene", "scene1"]

  # --- profile "ros": a ROS 1 master and artprof-ros (json_prolog's services etc.) ----
  rosmaster:
    profiles: [ros]
    build:
      context: ..
      dockerfile: docker/ros.Dockerfile
    image: artprof-ros:latest
    entrypoint: ["rosmaster"]
    command: ["--core", "-p", "11311"]
    environment:
      # The name other containers reach it by (the container's own hostname would not
      # resolve elsewhere).
      ROS_HOSTNAME: rosmaster
    ports:
      - "11311:11311"

  ros:
    profiles: [ros]
    build:
      context: ..
      dockerfile: docker/ros.Dockerfile
    image: artprof-ros:latest
    depends_on:
      server:
        condition: service_healthy
      rosmaster:
        condition: service_started
    environment:
      ROS_MASTER_URI: http://rosmaster:11311
      # ROS_IP/ROS_HOSTNAME unset: artprof-ros advertises its address on the route to
      # the master (this container's IP on the compose network).
      ARTPROF_SERVER: http://server:8000
      # ARTPROF_TOKEN: change-me   # when the server has ARTPROF_API_TOKEN
    command: ["--server", "http://server:8000", "--labels", "/labels.txt"]
    volumes:
      # The detector's class-id labels (line i is id i). Set ROS_LABELS (a compose
      # variable) to your detector's file.
      - type: bind
        source: ${ROS_LABELS:-../robot_bridge/ros/examples/labels.txt}
        target: /labels.txt
        read_only: true
        bind:
          create_host_path: false

  # --- the fleet profile -------------------------------------------------------------
  postgres:
    image: postgres:16
    profiles: [fleet]
    environment:
      POSTGRES_USER: artprof
      POSTGRES_DB: artprof
      # Set ARTPROF_DB_PASSWORD (compose variable, e.g. in docker/.env) for anything
      # but a local trial.
      POSTGRES_PASSWORD: ${ARTPROF_DB_PASSWORD:-artprof}
    volumes:
      - type: volume
        source: artprof-postgres
        target: /var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "artprof", "-d", "artprof"]
      interval: 5s
      timeout: 5s
      start_period: 10s
      retries: 10
    restart: unless-stopped

  replica-1:
    <<: *replica
    environment:
      <<: *replica-environment
      ARTPROF_STORE_REPLICA: replica-1

  replica-2:
    <<: *replica
    environment:
      <<: *replica-environment
      ARTPROF_STORE_REPLICA: replica-2

  proxy:
    image: nginx:1.27-alpine
    profiles: [fleet]
    ports:
      - "8080:8080"
    volumes:
      - type: bind
        source: ./fleet/nginx.conf
        target: /etc/nginx/nginx.conf
        read_only: true
        bind:
          create_host_path: false
    depends_on:
      replica-1:
        condition: service_healthy
      replica-2:
        condition: service_healthy
    restart: unless-stopped

volumes:
  artprof-data:
  artprof-postgres:
