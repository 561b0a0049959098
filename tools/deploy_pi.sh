#!/usr/bin/env bash
# Deploy ALEX to a Raspberry Pi: copy the project over ssh, make its venv, and
# install and restart the alex systemd service.
#
#   tools/deploy_pi.sh [--dry-run] [--dir DIR] HOST
#   (an option value may not start with "-": give such a DIR as ./-DIR)
#
#   HOST       what ssh takes: pi@alex.local, or a Host from ~/.ssh/config;
#              letters, digits and . _ - @ only (a ':' would make rsync copy to
#              the path after it, outside ~/DIR; name an IPv6 address in
#              ~/.ssh/config)
#   --dir DIR  where on the Pi, relative to the user's home (default: alex);
#              spaces are fine, but not " ' \ $ ` or control characters
#              (the systemd unit cannot hold them)
#   --dry-run  print every command and the remote script; touch nothing
#
# On the Pi, once: sudo apt install python3-venv python3-lgpio rsync
# The venv is made with --system-site-packages so Debian's python3-lgpio is
# used (lgpio is the only GPIO library that works on a Pi 5), and pip only
# ever installs into that venv, never into the system Python (PEP 668).
set -euo pipefail

usage() {
    printf 'usage: %s [--dry-run] [--dir DIR] HOST\n' "${0##*/}" >&2
}

die() {
    printf 'deploy_pi: error: %s\n' "$1" >&2
    exit 2
}

dry_run=0
remote_dir="alex"
host=""
while [ "$#" -gt 0 ]; do
    case "$1" in
        -n|--dry-run) dry_run=1 ;;
        --dir)
            [ "$#" -ge 2 ] || die "--dir needs a directory"
            case "$2" in
                -*) die "--dir needs a directory, not the option '$2' (a directory starting with '-' can be given as ./$2)" ;;
            esac
            remote_dir="$2"
            shift ;;
        --dir=*) die "write --dir DIR, with a space: '$1' is not understood" ;;
        -h|--help) usage; exit 0 ;;
        -*) usage; die "unknown option: $1" ;;
        *)
            [ -z "$host" ] || die "one HOST only (got '$host' and '$1')"
            host="$1" ;;
    esac
    shift
done
[ -n "$host" ] || { usage; die "which Pi? give HOST, e.g. pi@alex.local"; }
case "$host" in
    -*) die "HOST must not start with '-' (ssh would take '$host' as an option)" ;;
    *:*) die "HOST $(printf '%q' "$host") must not contain ':' (rsync would copy to the path after it, outside the Pi user's home): give user@host, or name an IPv6 address as a Host in ~/.ssh/config" ;;
    *[!A-Za-z0-9._@-]*) die "HOST $(printf '%q' "$host") has a character ssh does not take in a host name: use letters, digits and . _ - @ (or a Host from ~/.ssh/config)" ;;
    *@*@*) die "HOST '$host' has more than one '@': give user@host" ;;
esac
case "$remote_dir" in
    /*|*..*|"~"*|"") die "--dir must be a path inside the Pi user's home, not $(printf '%q' "$remote_dir")" ;;
    *[\"\'\\\$\`]*|*[[:cntrl:]]*)
        die "--dir $(printf '%q' "$remote_dir") has a character the Pi's systemd unit cannot hold (\" ' \\ \$ \` or a control character): choose a plain name" ;;
esac

# DIR without its ./ segments, doubled or trailing slashes: "./", "./." and
# "a//b/" are ".", "." and "a/b". rsync --delete into the home directory itself
# would delete everything else there, so that is refused.
normalise_dir() {
    local dir="/$1/"
    while [[ "$dir" == *"/./"* ]]; do dir="${dir//\/.\//\/}"; done
    while [[ "$dir" == *"//"* ]]; do dir="${dir//\/\//\/}"; done
    dir="${dir#/}"
    printf '%s' "${dir%/}"
}
remote_dir="$(normalise_dir "$remote_dir")"
[ -n "$remote_dir" ] ||
    die "--dir must name a directory for ALEX inside the Pi user's home, not the home itself (rsync --delete would empty it); e.g. --dir alex"
# normalise_dir took ./ off ./-DIR: put it back, so that neither rsync nor the
# Pi's cd takes the directory for an option
case "$remote_dir" in
    -*) remote_dir="./$remote_dir" ;;
esac

for tool in ssh rsync; do
    if ! command -v "$tool" >/dev/null 2>&1; then
        [ "$dry_run" -eq 1 ] ||
            die "$tool is not installed here: on Debian/Ubuntu run 'sudo apt install openssh-client rsync'"
        printf 'deploy_pi: note: %s is not installed here; a real run needs it\n' "$tool" >&2
    fi
done

script_dir="${BASH_SOURCE[0]%/*}"
[ "$script_dir" != "${BASH_SOURCE[0]}" ] || script_dir="."
project_root="$(cd "$script_dir/.." && pwd)"
[ -f "$project_root/pyproject.toml" ] || die "cannot find the project next to $script_dir"

run() {
    if [ "$dry_run" -eq 1 ]; then
        printf '+'
        printf ' %q' "$@"
        printf '\n'
    else
        "$@"
    fi
}

remote_script="$project_root/tools/deploy_pi_remote.sh"
[ -f "$remote_script" ] || die "missing $remote_script"

printf 'Deploying %s to %s:~/%s\n' "$project_root" "$host" "$remote_dir"
run rsync -az --delete \
    --filter=':- .gitignore' \
    --exclude='.git/' --exclude='.venv/' --exclude='venv/' --exclude='.tox/' \
    --exclude='__pycache__/' --exclude='*.pyc' --exclude='.pytest_cache/' \
    --exclude='.hypothesis/' --exclude='.mypy_cache/' \
    -e ssh \
    "$project_root/" "$host:$remote_dir/"
# The remote command is one string for the remote shell: quote DIR for it here.
remote_command="bash -s -- $(printf '%q' "$remote_dir")"
if [ "$dry_run" -eq 1 ]; then
    run ssh "$host" "$remote_command"
    printf '  (stdin of ssh: %s)\n' "$remote_script"
    printf '\nDry run: nothing was copied or restarted. After a real run, follow the logs with:\n'
else
    # shellcheck disable=SC2029  # expanding on this side is the point: DIR is %q-quoted
    ssh "$host" "$remote_command" <"$remote_script"
    printf '\nalex.service is restarted on %s. Follow its logs with:\n' "$host"
fi
printf '  ssh %q journalctl -u alex -f\n' "$host"
