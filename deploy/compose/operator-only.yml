# The operator machine of a two-machine deployment: operator-side services + router-operator,
# dialing the robot machine's router. Use from the repo root:
#
#   ROBOT_HOST=192.0.2.10 \
#     docker compose -f docker-compose.yml -f deploy/compose/operator-only.yml up -d
#
# ROBOT_HOST is the robot machine's IP address (or `host-gateway`: this machine itself).
# The operator router still dials the *name* router-robot, mapped to ROBOT_HOST here, so
# the robot router's certificate (CN and SAN router-robot) verifies without extra SANs.
# ROBOT_ROUTER_PORT (default 7447) is the port the robot machine publishes.
# The robot-side services get a profile nobody enables, so they stay down here.
services:
  router-operator:
    environment:
      TELEOP_ROUTER__ZENOH__CONNECT: '["tls/router-robot:${ROBOT_ROUTER_PORT:-7447}"]'
    extra_hosts:
      - "router-robot:${ROBOT_HOST:?set ROBOT_HOST to the robot machine's IP address}"
  router-robot:
    profiles: [robot-side]
  robot_driver:
    profiles: [robot-side]
  force_mapper:
    profiles: [robot-side]
