#!/usr/bin/env bash
# Usage: scripts/make_keystore.sh KEYSTORE [ENCLAVE...]
#
# Makes (or adds enclaves to) a DDS Security keystore in the SROS2 layout, with openssl only
# (`ros2 security` / sros2 is not on PyPI):
#   KEYSTORE/private/{identity_ca,permissions_ca}.key.pem   the two CA keys (mode 600)
#   KEYSTORE/public/{identity_ca,permissions_ca}.cert.pem   their self-signed certificates
#   KEYSTORE/enclaves/governance.{xml,p7s}                   domain rules, signed by the permissions CA
#   KEYSTORE/enclaves/<ENCLAVE>/                             one per enclave, e.g. enclaves/ev/vehicle_plant:
#       cert.pem key.pem           the participant's identity (CN=<ENCLAVE>), signed by the identity CA
#       permissions.{xml,p7s}      its grant (publish and subscribe every topic on domains 0..232),
#                                  signed by the permissions CA
#       identity_ca.cert.pem permissions_ca.cert.pem governance.p7s   symlinks, as sros2 makes them
# Default enclaves: /ev/vehicle_plant /ev/driver_model /ev/drive_cycle /ev/operator.
# An existing keystore keeps its CAs and governance; an existing enclave is kept as it is.
#
# Governance (why not SROS2's default): RustDDS 0.15.1 drops samples whose payload length is not a
# multiple of 4 when data_protection_kind is SIGN or ENCRYPT, so data protection is NONE here and
# the whole RTPS message is encrypted instead (rtps, discovery, liveliness and metadata protection
# ENCRYPT): payloads are still encrypted and authenticated on the wire. README "DDS Security".
#
# Run a node with it:
#   ROS_SECURITY_KEYSTORE=KEYSTORE ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce \
#     target/release/vehicle_plant --ros-args --enclave /ev/vehicle_plant
set -euo pipefail

SELF="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/$(basename "${BASH_SOURCE[0]}")"
if [[ $# -eq 0 || "$1" == "-h" || "$1" == "--help" ]]; then
    sed -n '2,/^set -euo/p' "$SELF" | sed '$d; s/^# \{0,1\}//'
    [[ $# -eq 0 ]] && exit 2
    exit 0
fi
command -v openssl >/dev/null || { echo "make_keystore.sh: openssl not found" >&2; exit 1; }

KS="$1"
shift
ENCLAVES=("$@")
[[ ${#ENCLAVES[@]} -gt 0 ]] || ENCLAVES=(/ev/vehicle_plant /ev/driver_model /ev/drive_cycle /ev/operator)
DAYS=3650
umask 077

for enclave in "${ENCLAVES[@]}"; do
    # The same rule as the nodes (src/ros/security.rs): absolute, tokens of [A-Za-z0-9_].
    if ! [[ "$enclave" =~ ^(/[A-Za-z_][A-Za-z0-9_]*)+$ ]]; then
        echo "make_keystore.sh: enclave '$enclave' is not an absolute name like /ev/vehicle_plant" >&2
        exit 2
    fi
done

mkdir -p "$KS/private" "$KS/public" "$KS/enclaves"
KS="$(cd "$KS" && pwd)"
ks_name="$(basename "$KS")"
log() { echo "make_keystore.sh: $*" >&2; }

new_key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

# CA_NAME: identity_ca or permissions_ca. Self-signed, CA:TRUE.
make_ca() {
    local name=$1 key="$KS/private/$1.key.pem" cert="$KS/public/$1.cert.pem"
    if [[ -f "$key" && -f "$cert" ]]; then
        log "$name: kept"
        return
    fi
    new_key "$key"
    openssl req -x509 -new -key "$key" -out "$cert" -days "$DAYS" -sha256 \
        -subj "/O=ev_plant/CN=ev_plant $name ($ks_name)" \
        -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign
    chmod 644 "$cert"
    log "$name: made $cert"
}
make_ca identity_ca
make_ca permissions_ca

# smime_sign IN OUT: S/MIME-sign a document with the permissions CA (what DDS Security reads).
smime_sign() {
    openssl smime -sign -text -in "$1" -out "$2" \
        -signer "$KS/public/permissions_ca.cert.pem" -inkey "$KS/private/permissions_ca.key.pem"
    chmod 644 "$2"
}

GOV="$KS/enclaves/governance.xml"
if [[ ! -f "$KS/enclaves/governance.p7s" ]]; then
    cat > "$GOV" <<'XML'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>0</min><max>232</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <!-- NONE, not ENCRYPT: RustDDS 0.15.1 rejects protected payloads whose length is not a
               multiple of 4. rtps_protection_kind ENCRYPT above still encrypts every message. -->
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
    chmod 644 "$GOV"
    smime_sign "$GOV" "$KS/enclaves/governance.p7s"
    log "governance: made $KS/enclaves/governance.p7s"
fi

not_before=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+$DAYS days" +%Y-%m-%dT%H:%M:%S)
for enclave in "${ENCLAVES[@]}"; do
    dir="$KS/enclaves${enclave}"
    if [[ -f "$dir/cert.pem" && -f "$dir/permissions.p7s" ]]; then
        log "enclave $enclave: kept"
        continue
    fi
    mkdir -p "$dir"
    new_key "$dir/key.pem"
    # openssl's -subj separates with '/': the slashes of the enclave name are escaped.
    openssl req -new -key "$dir/key.pem" -subj "/CN=${enclave//\//\\/}" -out "$dir/req.pem"
    openssl x509 -req -in "$dir/req.pem" -out "$dir/cert.pem" -days "$DAYS" -sha256 \
        -CA "$KS/public/identity_ca.cert.pem" -CAkey "$KS/private/identity_ca.key.pem" \
        -set_serial "0x$(openssl rand -hex 8)" 2>/dev/null
    rm -f "$dir/req.pem"
    chmod 644 "$dir/cert.pem"
    cat > "$dir/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="${enclave}">
      <subject_name>CN=${enclave}</subject_name>
      <validity>
        <not_before>${not_before}</not_before>
        <not_after>${not_after}</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>0</min><max>232</max></id_range>
        </domains>
        <publish><topics><topic>*</topic></topics></publish>
        <subscribe><topics><topic>*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
    chmod 644 "$dir/permissions.xml"
    smime_sign "$dir/permissions.xml" "$dir/permissions.p7s"
    # Relative links, so the keystore can be moved as a whole.
    up=$(realpath --relative-to="$dir" "$KS")
    ln -sfn "$up/public/identity_ca.cert.pem" "$dir/identity_ca.cert.pem"
    ln -sfn "$up/public/permissions_ca.cert.pem" "$dir/permissions_ca.cert.pem"
    ln -sfn "$up/enclaves/governance.p7s" "$dir/governance.p7s"
    log "enclave $enclave: made $dir"
done
