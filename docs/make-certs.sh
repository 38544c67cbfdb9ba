#!/bin/sh
# A CA and certificates for an authenticated flatcrypt link (mutual TLS).
#
#   sh docs/make-certs.sh DIR CLOUD_SAN [PLANT ...]
#
# CLOUD_SAN lists the names the plants (or the router) use to reach the
# cloud, e.g. "DNS:cloud.example.org,IP:192.0.2.10". Writes into DIR:
# ca.pem and ca.key (the CA; made once, reused on later runs), cloud.crt and
# cloud.key, and PLANT.crt and PLANT.key for each plant name. Keep every
# .key file (above all ca.key) on its own machine; ca.pem goes everywhere.
set -eu
[ $# -ge 2 ] || { echo "usage: $0 DIR CLOUD_SAN [PLANT ...]" >&2; exit 2; }
dir=$1; san=$2; shift 2
mkdir -p "$dir"
cd "$dir"
umask 077

key() {
  openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1.key"
}

if [ ! -f ca.key ]; then
  key ca
  openssl req -x509 -new -key ca.key -sha256 -days 3650 -subj "/CN=flatcrypt CA" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" -out ca.pem
fi

# leaf NAME SUBJECT_ALT_NAMES EXTENDED_KEY_USAGES
leaf() {
  key "$1"
  openssl req -new -key "$1.key" -subj "/CN=$1" -out "$1.csr"
  printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=%s\nsubjectAltName=%s\n' \
    "$3" "$2" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca.key -CAcreateserial \
    -sha256 -days 825 -extfile "$1.ext" -out "$1.crt"
  rm "$1.csr" "$1.ext"
}

# The cloud accepts plants (server) and may connect to a router (client).
leaf cloud "$san" serverAuth,clientAuth
for plant in "$@"; do
  leaf "$plant" "DNS:$plant" clientAuth
done
