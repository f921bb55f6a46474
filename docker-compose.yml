# dexteleop: the simulated stack, operator side and robot side on separate networks.
#
#   deploy/build-image.sh && deploy/make-certs.sh     # once: image + TLS material
#
# DEXTELEOP_CERTS (default ./deploy/certs): where make-certs.sh put the TLS material.
# DEXTELEOP_IMAGE (default dexteleop:local): the image of every service.
#   docker compose up -d                              # (or docker-compose up -d)
#
# operator_net: capture, hand_mapper, arm_mapper, exoskeleton_driver, router-operator
# robot_net:    robot_driver, force_mapper, router-robot
# wan:          router-operator <-> router-robot only (mTLS + access control)
# operator_net and robot_net are internal: nothing on them reaches the other side, or the
# outside, except through its router. Two machines: see docs/deploy.md and deploy/compose/.
#
# Compose Specification (no `version:`), accepted by `docker compose` v2 and by
# docker-compose 1.29.

x-teleop: &teleop
  image: ${DEXTELEOP_IMAGE:-dexteleop:local}
  init: true
  stop_grace_period: 5s
  restart: "no"

x-stack-config: &stack-config ./deploy/config/stack.toml:/etc/dexteleop/stack.toml:ro
x-ca: &ca ${DEXTELEOP_CERTS:-./deploy/certs}/ca/cert.pem:/etc/dexteleop/certs/ca.pem:ro
x-acl: &acl ./deploy/zenoh/access_control.json5:/etc/dexteleop/zenoh/access_control.json5:ro
x-operator-id: &operator-id ${DEXTELEOP_CERTS:-./deploy/certs}/operator:/etc/dexteleop/certs/identity:ro
x-robot-id: &robot-id ${DEXTELEOP_CERTS:-./deploy/certs}/robot:/etc/dexteleop/certs/identity:ro

services:
  # ------------------------------------------------------------------ robot side
  router-robot:
    <<: *teleop
    command: [run, router, --config, /etc/dexteleop/stack.toml]
    volumes:
      - *stack-config
      - *ca
      - *acl
      - ${DEXTELEOP_CERTS:-./deploy/certs}/router-robot:/etc/dexteleop/certs/identity:ro
    networks: [robot_net, wan]

  robot_driver:
    <<: *teleop
    command: [run, robot_driver, --config, /etc/dexteleop/stack.toml]
    environment:
      TELEOP__ZENOH__CONNECT: '["tls/router-robot:7447"]'
    volumes: [*stack-config, *ca, *robot-id]
    networks: [robot_net]
    depends_on: [router-robot]

  force_mapper:
    <<: *teleop
    command: [run, force_mapper, --config, /etc/dexteleop/stack.toml]
    environment:
      TELEOP__ZENOH__CONNECT: '["tls/router-robot:7447"]'
    volumes: [*stack-config, *ca, *robot-id]
    networks: [robot_net]
    depends_on: [router-robot]

  # --------------------------------------------------------------- operator side
  router-operator:
    <<: *teleop
    command: [run, router, --config, /etc/dexteleop/stack.toml]
    environment:
      # the link to the robot side (deploy/compose/operator-only.yml for two machines)
      TELEOP_ROUTER__ZENOH__CONNECT: '["tls/router-robot:7447"]'
    volumes:
      - *stack-config
      - *ca
      - *acl
      - ${DEXTELEOP_CERTS:-./deploy/certs}/router-operator:/etc/dexteleop/certs/identity:ro
    networks: [operator_net, wan]

  capture:
    <<: *teleop
    command: [run, capture, --config, /etc/dexteleop/stack.toml]
    environment:
      TELEOP__ZENOH__CONNECT: '["tls/router-operator:7447"]'
    volumes: [*stack-config, *ca, *operator-id]
    networks: [operator_net]
    depends_on: [router-operator]

  hand_mapper:
    <<: *teleop
    command: [run, hand_mapper, --config, /etc/dexteleop/stack.toml]
    environment:
      TELEOP__ZENOH__CONNECT: '["tls/router-operator:7447"]'
    volumes: [*stack-config, *ca, *operator-id]
    networks: [operator_net]
    depends_on: [router-operator]

  arm_mapper:
    <<: *teleop
    command: [run, arm_mapper, --config, /etc/dexteleop/stack.toml]
    environment:
      TELEOP__ZENOH__CONNECT: '["tls/router-operator:7447"]'
    volumes: [*stack-config, *ca, *operator-id]
    networks: [operator_net]
    depends_on: [router-operator]

  exoskeleton_driver:
    <<: *teleop
    command: [run, exoskeleton_driver, --config, /etc/dexteleop/stack.toml]
    environment:
      TELEOP__ZENOH__CONNECT: '["tls/router-operator:7447"]'
    volumes: [*stack-config, *ca, *operator-id]
    networks: [operator_net]
    depends_on: [router-operator]

networks:
  operator_net:
    internal: true
  robot_net:
    internal: true
  wan: {}
