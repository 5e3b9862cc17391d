# Hosts as Linux network namespaces, for a fleet run on one machine (sourced, not run; needs root).
# Every host (a robot, the coordinator) gets its own network namespace with one interface, eth0, whose
# veth peer sits on a bridge in a "switch" namespace: nothing is created in the machine's own namespace, so
# its interfaces and routes are never touched. Each host also gets its own mount namespace with a private
# /dev/shm: Fast DDS's shared-memory transport then cannot carry traffic between hosts either, and every
# byte between them crosses the bridge. Each host's Fast DDS profile (netns_dds_profile) whitelists its eth0
# address and names every host of the run as an initial peer (unicast discovery on the bridge subnet only).
#
#   netns_up ID HOST...     create the switch and the hosts (ID: a short tag unique among live runs;
#                           HOST: [a-z0-9]+); NETNS_IP[HOST] is each host's address on 10.77.0.0/24
#   netns_exec HOST CMD...  run CMD inside HOST's network and mount namespaces (cwd and environment kept)
#   netns_dds_profile HOST FILE   write HOST's Fast DDS profile to FILE
#   netns_down              delete every namespace, mount and directory netns_up created (idempotent; call
#                           it from an EXIT trap: it also cleans up after a netns_up that failed halfway)
# The processes inside must be stopped before netns_down (a namespace is deleted with its last process).
declare -gA NETNS_IP=()
NETNS_TAG=""; NETNS_DIR=""; NETNS_SWITCH=""; NETNS_HOSTS=()
NETNS_SUBNET_PREFIX=10.77.0

_netns_name() { echo "pkf${NETNS_TAG}-$1"; }

netns_up() {
  local tag=$1 host ns i=0 ip
  shift
  command -v ip > /dev/null && command -v nsenter > /dev/null && command -v unshare > /dev/null \
    || { echo "netns: needs ip (iproute2), nsenter and unshare (util-linux)" >&2; return 1; }
  [ "$(id -u)" = 0 ] || { echo "netns: network namespaces need root" >&2; return 1; }
  [[ "$tag" =~ ^[a-z0-9]{1,8}$ ]] || { echo "netns: bad tag '$tag'" >&2; return 1; }
  NETNS_TAG=$tag
  NETNS_SWITCH=$(_netns_name sw)
  NETNS_DIR="/tmp/picker_fleet_netns_$tag"
  if ip netns list | grep -q "^pkf${tag}-"; then
    echo "netns: namespaces pkf${tag}-* exist already (another run with tag $tag?)" >&2; NETNS_TAG=""; return 1
  fi
  mkdir -p "$NETNS_DIR" || return 1
  # Persistent mount namespaces are bound to files on a private mount.
  mount --bind "$NETNS_DIR" "$NETNS_DIR" && mount --make-private "$NETNS_DIR" || return 1
  ip netns add "$NETNS_SWITCH" || return 1
  ip -n "$NETNS_SWITCH" link add br0 type bridge || return 1
  ip -n "$NETNS_SWITCH" link set br0 up || return 1
  for host in "$@"; do
    [[ "$host" =~ ^[a-z0-9]+$ ]] || { echo "netns: bad host name '$host'" >&2; return 1; }
    i=$((i + 1)); ns=$(_netns_name "$host"); ip="$NETNS_SUBNET_PREFIX.$((10 + i))"
    NETNS_HOSTS+=("$host")
    ip netns add "$ns" || return 1
    # The veth pair is created inside the host namespace, its peer moved straight into the switch.
    ip -n "$ns" link add eth0 type veth peer name "p$i" netns "$NETNS_SWITCH" || return 1
    ip -n "$NETNS_SWITCH" link set "p$i" master br0 up || return 1
    ip -n "$ns" addr add "$ip/24" dev eth0 || return 1
    ip -n "$ns" link set eth0 up || return 1
    ip -n "$ns" link set lo up || return 1
    NETNS_IP[$host]=$ip
    touch "$NETNS_DIR/$host.mnt" || return 1
    unshare --mount="$NETNS_DIR/$host.mnt" --propagation private \
      sh -c 'mount -t tmpfs -o size=2g,mode=1777 picker_fleet_shm /dev/shm' || return 1
  done
}

netns_exec() {
  local host=$1
  shift
  [ -n "${NETNS_IP[$host]:-}" ] || { echo "netns: no host '$host'" >&2; return 1; }
  nsenter --net="/run/netns/$(_netns_name "$host")" --mount="$NETNS_DIR/$host.mnt" --wd="$PWD" -- "$@"
}

netns_dds_profile() {
  local host=$1 file=$2 h peers=""
  for h in "${NETNS_HOSTS[@]}"; do
    peers+="          <locator><udpv4><address>${NETNS_IP[$h]}</address></udpv4></locator>"$'\n'
  done
  cat > "$file" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile of fleet host $host (scripts/lib/netns.sh): shared memory inside the host (its private
     /dev/shm), UDPv4 only on its eth0 (${NETNS_IP[$host]}), unicast discovery with every host of the run as
     an initial peer. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>picker_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
        <port_queue_capacity>512</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>picker_udp_eth0</transport_id>
        <type>UDPv4</type>
        <!-- Initial peers reach participant ids 0..N-1 of each host (default 4): a robot host runs up to 8
             node processes, and two of ids >= 4 on different hosts would otherwise never meet. -->
        <maxInitialPeersRange>16</maxInitialPeersRange>
        <interfaceWhiteList><address>${NETNS_IP[$host]}</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="picker_fleet_participant" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>picker_shm</transport_id>
          <transport_id>picker_udp_eth0</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>${NETNS_IP[$host]}</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
$peers          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
EOF
}

netns_down() {
  local host ns
  [ -n "$NETNS_TAG" ] || return 0
  for host in "${NETNS_HOSTS[@]}"; do
    umount "$NETNS_DIR/$host.mnt" 2> /dev/null
    ns=$(_netns_name "$host")
    ip netns list | grep -q "^$ns\b" && ip netns del "$ns"
  done
  ip netns list | grep -q "^$NETNS_SWITCH\b" && ip netns del "$NETNS_SWITCH"
  # Hosts added before a failure but not yet in NETNS_HOSTS.
  for ns in $(ip netns list | awk '{print $1}' | grep "^pkf${NETNS_TAG}-"); do ip netns del "$ns"; done
  if [ -n "$NETNS_DIR" ] && [ -d "$NETNS_DIR" ]; then
    for f in "$NETNS_DIR"/*.mnt; do [ -e "$f" ] && umount "$f" 2> /dev/null; done
    umount "$NETNS_DIR" 2> /dev/null
    rm -rf "$NETNS_DIR"
  fi
  NETNS_TAG=""; NETNS_HOSTS=(); NETNS_IP=()
  return 0
}
