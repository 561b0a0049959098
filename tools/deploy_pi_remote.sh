#!/usr/bin/env bash
# The Pi's half of tools/deploy_pi.sh: run there as `bash -s -- DIR` over ssh,
# with DIR the project's directory relative to the user's home.
set -euo pipefail
cd "$HOME"
project="$(cd -- "$1" && pwd)"
user_name="$(id -un)"
# The unit holds the path as systemd reads it: ExecStart's is quoted (spaces
# are fine) and % is written %%; a quote, backslash, $, backquote or control
# character cannot be held at all (deploy_pi.sh refuses such a DIR; this also
# covers the home directory's own path).
case "$project" in
    *[\"\'\\\$\`]*|*[[:cntrl:]]*)
        echo "deploy_pi (on the Pi): the path $project has a character a systemd unit cannot hold (\" ' \\ \$ \` or a control character): choose another --dir" >&2
        exit 2 ;;
esac
if ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
    echo "deploy_pi (on the Pi): python3-venv is missing: sudo apt install python3-venv python3-lgpio" >&2
    exit 2
fi
venv="$project/.venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv --system-site-packages "$venv"
elif ! grep -qiE '^include-system-site-packages *= *true' "$venv/pyvenv.cfg" 2>/dev/null; then
    # An older venv that cannot see Debian's python3-lgpio: running venv again
    # over it rewrites pyvenv.cfg and keeps what is installed.
    python3 -m venv --system-site-packages "$venv"
    echo "deploy_pi (on the Pi): $venv now uses the system site packages (for python3-lgpio)"
fi
"$project/.venv/bin/python" -m pip install --quiet --upgrade -e "$project"
if ! "$project/.venv/bin/python" -c 'import lgpio' >/dev/null 2>&1; then
    echo "deploy_pi (on the Pi): warning: lgpio is not importable: sudo apt install python3-lgpio" >&2
fi
# For sed's replacement side: a path may hold the | delimiter, & or \.
sed_escape() {
    printf '%s' "$1" | sed -e 's/[\\|&]/\\&/g'
}
# systemd refuses to start a unit whose SupplementaryGroups names a group that
# does not exist (some images have no gpio group): keep only those that do.
groups=""
for group in gpio dialout; do
    if getent group "$group" >/dev/null; then groups="${groups:+$groups }$group"; fi
done
if [ -n "$groups" ]; then
    groups_edit="s|^SupplementaryGroups=.*|SupplementaryGroups=$groups|"
else
    groups_edit="/^SupplementaryGroups=/d"
fi
sed -e "s|@USER@|$(sed_escape "$user_name")|g" -e "s|@PROJECT@|$(sed_escape "${project//%/%%}")|g" \
    -e "$groups_edit" "$project/tools/alex.service" |
    sudo tee /etc/systemd/system/alex.service >/dev/null
sudo install -m 0644 "$project/tools/99-alex-uno.rules" /etc/udev/rules.d/99-alex-uno.rules
sudo udevadm control --reload-rules
sudo udevadm trigger --subsystem-match=tty || true
for group in dialout gpio; do
    if getent group "$group" >/dev/null && ! id -nG "$user_name" | grep -qw "$group"; then
        sudo usermod -aG "$group" "$user_name"
        echo "deploy_pi (on the Pi): added $user_name to $group (log in again for a shell to see it)"
    fi
done
sudo systemctl daemon-reload
sudo systemctl enable alex.service >/dev/null
sudo systemctl restart alex.service
systemctl --no-pager --lines=0 status alex.service || true
