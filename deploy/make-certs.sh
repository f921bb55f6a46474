#!/usr/bin/env bash
# Make the TLS material for a dexteleop deployment (development CA; keep ca/key.pem off the robot).
#
#   deploy/make-certs.sh [OUT_DIR]          # default OUT_DIR: deploy/certs (gitignored)
#   deploy/make-certs.sh --force [OUT_DIR]  # remake everything
#
# Layout written (every identity: cert.pem + key.pem, EC P-256, signed by ca/cert.pem):
#   ca/                 the deployment's CA (root_ca_certificate of every node)
#   router-operator/    operator-side router: TLS server cert + client cert for the router link
#   router-robot/       robot-side router (the one a remote operator connects to)
#   operator/           identity of operator-side services (may command the robot)
#   robot/              identity of robot-side services (may publish state, never command)
#   untrusted/ca/       a second CA nobody trusts, and
#   untrusted/operator/ a cert with CN=operator signed by it: must be refused at connect
#
# Routers are reached by name, and zenoh checks the server name on connect: put every
# name or address the other machine uses to reach a router in its SANs, e.g.
#   ROUTER_ROBOT_SANS="DNS:robot.lab.example,IP:192.0.2.10" deploy/make-certs.sh
set -euo pipefail

force=0
if [[ "${1:-}" == "--force" ]]; then force=1; shift; fi
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
out="${1:-$here/certs}"
days="${CERT_DAYS:-825}"

command -v openssl >/dev/null || { echo "error: openssl not found: apt-get install openssl" >&2; exit 1; }

if [[ $force -eq 0 && -s "$out/ca/cert.pem" && -s "$out/untrusted/operator/key.pem" ]]; then
  echo "certificates exist in $out: skipping (use --force to remake)"
  exit 0
fi
rm -rf "$out"
mkdir -p "$out"
umask 077

new_ca() {  # new_ca DIR CN
  mkdir -p "$1"
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1/key.pem" 2>/dev/null
  openssl req -x509 -new -key "$1/key.pem" -sha256 -days "$days" -subj "/O=dexteleop/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out "$1/cert.pem"
}

new_leaf() {  # new_leaf CA_DIR DIR CN SANS
  local ca="$1" dir="$2" cn="$3" sans="$4"
  mkdir -p "$dir"
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$dir/key.pem" 2>/dev/null
  openssl req -new -key "$dir/key.pem" -subj "/O=dexteleop/CN=$cn" -out "$dir/req.csr"
  # Both EKUs: routers serve TLS and also dial the other router; services only dial,
  # but serverAuth costs nothing and lets a service listen in peer mode.
  cat >"$dir/ext.cnf" <<EOF
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=serverAuth,clientAuth
subjectAltName=$sans
EOF
  openssl x509 -req -in "$dir/req.csr" -CA "$ca/cert.pem" -CAkey "$ca/key.pem" -CAcreateserial \
    -sha256 -days "$days" -extfile "$dir/ext.cnf" -out "$dir/cert.pem" 2>/dev/null
  rm -f "$dir/req.csr" "$dir/ext.cnf"
}

local_sans="DNS:localhost,IP:127.0.0.1"
new_ca "$out/ca" "dexteleop-ca"
new_leaf "$out/ca" "$out/router-operator" router-operator \
  "DNS:router-operator,$local_sans${ROUTER_OPERATOR_SANS:+,$ROUTER_OPERATOR_SANS}"
new_leaf "$out/ca" "$out/router-robot" router-robot \
  "DNS:router-robot,$local_sans${ROUTER_ROBOT_SANS:+,$ROUTER_ROBOT_SANS}"
new_leaf "$out/ca" "$out/operator" operator "DNS:operator,$local_sans"
new_leaf "$out/ca" "$out/robot" robot "DNS:robot,$local_sans"
new_ca "$out/untrusted/ca" "untrusted-ca"
new_leaf "$out/untrusted/ca" "$out/untrusted/operator" operator "DNS:operator,$local_sans"
rm -f "$out/ca/cert.srl" "$out/untrusted/ca/cert.srl"

# Containers read these as whatever user the image runs as: certs are public, keys are
# readable by the owner's group only. Bind-mount read-only.
find "$out" -type d -exec chmod 755 {} +
find "$out" -name cert.pem -exec chmod 644 {} +
find "$out" -name key.pem -exec chmod 640 {} +
for id in router-operator router-robot operator robot; do
  openssl verify -CAfile "$out/ca/cert.pem" "$out/$id/cert.pem" >/dev/null
done
echo "certificates written to $out (CA: $out/ca/cert.pem)"
