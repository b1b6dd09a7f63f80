# The pushlab system: one service per worker plus the router.
#
#   docker compose up --exit-code-from demo     with Docker (builds the image from ./Dockerfile)
#   pushlab up                                  the same services as local processes, no Docker needed
#   pushlab demo                                the main job: router + recorder + demo, then the log's summary
#
# Endpoints and the cell name come from the environment. Inside containers the router is reached by its service
# name; `pushlab up` sets loopback defaults (PUSHLAB_ROUTER_LISTEN, PUSHLAB_CONNECT = tcp/127.0.0.1:7447).
# The official router image can replace the `router` service: image eclipse/zenoh, command ["--listen",
# "tcp/0.0.0.0:7447", "--no-multicast-scouting"]; workers only need an endpoint to connect to.
# To scale out, run more cells (PUSHLAB_CELL=cell1 ...) against one router, or connect routers across machines.
name: pushlab

x-pushlab-worker: &worker
  image: pushlab:latest
  build: .
  working_dir: /app
  volumes:
    - ./datasets:/app/datasets
  stop_grace_period: 10s
  restart: on-failure:3

services:
  router:
    <<: *worker
    command: ["pushlab", "router", "--listen", "${PUSHLAB_ROUTER_LISTEN:-tcp/0.0.0.0:7447}"]
    ports:
      - "127.0.0.1:7447:7447"
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/127.0.0.1:7447}
    healthcheck:
      test: ["CMD", "pushlab", "health", "--router", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 20
      start_period: 2s
    stop_grace_period: 5s
    restart: unless-stopped

  recorder:
    <<: *worker
    command: ["pushlab", "record"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
      PUSHLAB_RECORD_OUT: ${PUSHLAB_RECORD_OUT:-}  # empty: datasets/runs/<UTC run name>
      PUSHLAB_RECORD_ROTATE_MB: ${PUSHLAB_RECORD_ROTATE_MB:-1024}
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "pushlab", "health", "recorder", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 20
      start_period: 1s
    # The recorder finalises its file on SIGTERM: give it time to drain its queue.
    stop_grace_period: 30s

  demo:
    <<: *worker
    command: ["pushlab", "demo-publisher"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
      PUSHLAB_DEMO_DURATION_S: ${PUSHLAB_DEMO_DURATION_S:-5}
      PUSHLAB_DEMO_SEED: ${PUSHLAB_DEMO_SEED:-0}
    depends_on:
      recorder:
        condition: service_healthy
    restart: "no"

  # The simulated PR2 (`pushlab up --profile sim`, or name it: `pushlab up sim`). Free-running and rendering by
  # default, for a person watching in Foxglove; experiments run it in lockstep (PUSHLAB_SIM_LOCKSTEP=true), where
  # every tick waits for its arm commands.
  sim:
    <<: *worker
    profiles: [sim]
    command: ["pushlab", "sim"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
      PUSHLAB_SIM_RENDER: ${PUSHLAB_SIM_RENDER:-true}
      PUSHLAB_SIM_LOCKSTEP: ${PUSHLAB_SIM_LOCKSTEP:-false}
      PUSHLAB_SIM_SEED: ${PUSHLAB_SIM_SEED:-0}
      PUSHLAB_SIM_OBJECTS: ${PUSHLAB_SIM_OBJECTS:-[food_box]}
      PUSHLAB_SIM_CAMERA_WIDTH: ${PUSHLAB_SIM_CAMERA_WIDTH:-640}
      PUSHLAB_SIM_CAMERA_HEIGHT: ${PUSHLAB_SIM_CAMERA_HEIGHT:-480}
      PUSHLAB_SIM_CAMERA_EVERY_TICKS: ${PUSHLAB_SIM_CAMERA_EVERY_TICKS:-1}
    depends_on:
      recorder:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "pushlab", "health", "sim", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 60
      start_period: 5s

  # Perception (ch. 3.3), with the simulator's profile: the table and object clusters of every camera frame, and
  # the tracked object through every perceptual proxy.
  segmenter:
    <<: *worker
    profiles: [sim]
    command: ["pushlab", "segmenter"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "pushlab", "health", "segmenter", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 30
      start_period: 2s

  tracker:
    <<: *worker
    profiles: [sim]
    command: ["pushlab", "tracker"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "pushlab", "health", "tracker", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 30
      start_period: 2s

  # The behaviour executor (ch. 3): serves control/behaviour, closes the loop tracker -> law -> arm.
  executor:
    <<: *worker
    profiles: [sim]
    command: ["pushlab", "executor"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "pushlab", "health", "executor", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 30
      start_period: 2s

  # The singulation planner (ch. 2): serves planning/singulate, pushing through the executor's
  # planning/push_request. `pushlab singulate --scene FILE` sets a scene and runs it against these services.
  singulation:
    <<: *worker
    profiles: [sim]
    command: ["pushlab", "singulation"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "pushlab", "health", "singulation", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 30
      start_period: 2s

  # The contact learner (ch. 4): serves learn/contact/score from the models shipped in datasets/models/contact
  # (rebuilt by the command in datasets/models/README.md); the executor asks it for behaviours whose contact is
  # `learned`. `pushlab up learner` runs it alone; PUSHLAB_LEARNER_LEARN=true learns from a replay instead.
  learner:
    <<: *worker
    profiles: [sim, learner]
    command: ["pushlab", "learner", "contact"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
      PUSHLAB_LEARNER_MODELS: ${PUSHLAB_LEARNER_MODELS:-[datasets/models/contact/straight.npz, datasets/models/contact/rotate.npz]}
      PUSHLAB_LEARNER_LEARN: ${PUSHLAB_LEARNER_LEARN:-false}
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "pushlab", "health", "learner", "--timeout", "2"]
      interval: 1s
      timeout: 5s
      retries: 30
      start_period: 2s

  # One push-to-goal episode against the services above (what `pushlab demo` runs): it exits when done.
  episode:
    <<: *worker
    profiles: [episode]
    command: ["pushlab", "episode"]
    environment:
      PUSHLAB_CONNECT: ${PUSHLAB_CONNECT:-tcp/router:7447}
      PUSHLAB_CELL: ${PUSHLAB_CELL:-cell0}
      PUSHLAB_EPISODE_OUT: ${PUSHLAB_EPISODE_OUT:-}
      PUSHLAB_EPISODE_OBJECT: ${PUSHLAB_EPISODE_OBJECT:-food_box}
      PUSHLAB_EPISODE_CONTROLLER: ${PUSHLAB_EPISODE_CONTROLLER:-centroid_alignment}
      PUSHLAB_EPISODE_PROXY: ${PUSHLAB_EPISODE_PROXY:-registered_model}
      PUSHLAB_EPISODE_PRIMITIVE: ${PUSHLAB_EPISODE_PRIMITIVE:-overhead_push}
      PUSHLAB_EPISODE_EPSILON_M: ${PUSHLAB_EPISODE_EPSILON_M:-0.01}
      PUSHLAB_EPISODE_PUSHES: ${PUSHLAB_EPISODE_PUSHES:-3}
    depends_on:
      sim:
        condition: service_healthy
      segmenter:
        condition: service_healthy
      tracker:
        condition: service_healthy
      executor:
        condition: service_healthy
    restart: "no"
