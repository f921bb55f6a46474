# The robot machine of a two-machine deployment: robot-side services + router-robot, which
# listens on the host's port 7447 (TLS, client certificates required) for router-operator.
# Use from the repo root:
#
#   docker compose -f docker-compose.yml -f deploy/compose/robot-only.yml up -d
#
# The operator-side services get a profile nobody enables, so they stay down here.
services:
  router-robot:
    ports:
      - "${ROBOT_ROUTER_PORT:-7447}:7447"
  router-operator:
    profiles: [operator-side]
  capture:
    profiles: [operator-side]
  hand_mapper:
    profiles: [operator-side]
  arm_mapper:
    profiles: [operator-side]
  exoskeleton_driver:
    profiles: [operator-side]
