#!/usr/bin/env bash
# A throwaway PostgreSQL server for the sweep tests (.ci/run and tests/test_sweep_workers.py use it).
#
#   scripts/ci_postgres.sh start DIR [PORT]   # initdb in DIR (created), start on 127.0.0.1:PORT
#                                             # (default 55432), trust auth; prints the URL
#   scripts/ci_postgres.sh stop DIR           # stop the server and remove DIR
#
# The binaries are Debian's (package postgresql: /usr/lib/postgresql/<version>/bin, the newest
# version found) or PG_BIN=<dir>. PostgreSQL refuses to run as root: as root the server runs as
# the `postgres` user (created by the Debian package), so DIR's parent must be traversable by it
# (a folder of its own under /tmp is). Exit code 3 when PostgreSQL is not installed.
set -euo pipefail

cmd=${1:-}
dir=${2:-}
port=${3:-55432}
[[ ($cmd == start || $cmd == stop) && -n $dir ]] || { echo "usage: $0 start DIR [PORT] | stop DIR" >&2; exit 2; }

bin=${PG_BIN:-}
if [[ -z $bin ]]; then
    bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1 || true)
    [[ -n $bin ]] || bin=$(dirname "$(command -v initdb 2>/dev/null || echo /nonexistent/initdb)")
fi
if [[ ! -x $bin/initdb || ! -x $bin/pg_ctl ]]; then
    echo "PostgreSQL is not installed (no initdb/pg_ctl in ${bin}): apt-get install postgresql, or set PG_BIN" >&2
    exit 3
fi

# runuser lives in /usr/sbin (util-linux), which a non-login root shell may not have on its PATH
RUNUSER=$(command -v runuser 2>/dev/null || ls /usr/sbin/runuser /sbin/runuser 2>/dev/null | head -n 1 || true)
as_db_user() {
    if [[ $(id -u) -ne 0 ]]; then
        "$@"
    elif [[ -n $RUNUSER ]]; then
        "$RUNUSER" -u postgres -- "$@"
    else
        su -s /bin/sh postgres -c "$(printf '%q ' "$@")"
    fi
}

if [[ $cmd == stop ]]; then
    if [[ -f $dir/data/postmaster.pid ]]; then
        as_db_user "$bin/pg_ctl" -D "$dir/data" stop -m immediate -w >/dev/null 2>&1 || true
    fi
    rm -rf "$dir"
    exit 0
fi

mkdir -p "$dir"
if [[ $(id -u) -eq 0 ]]; then
    id postgres >/dev/null 2>&1 || { echo "running as root needs the 'postgres' user (Debian's postgresql package creates it)" >&2; exit 3; }
    chown postgres "$dir"
fi
as_db_user "$bin/initdb" -D "$dir/data" -A trust -U postgres --no-sync >"$dir/initdb.log" 2>&1 \
    || { cat "$dir/initdb.log" >&2; exit 1; }
# the socket in DIR, TCP on the loopback only, fsync off (a test database: speed over durability)
as_db_user "$bin/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 60 \
    -o "-p $port -k $dir -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=300" start >/dev/null \
    || { cat "$dir/server.log" >&2; exit 1; }
echo "postgresql://postgres@127.0.0.1:$port/postgres"
