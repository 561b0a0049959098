#!/usr/bin/env bash
# The Pi's half of tools/deploy_pi.sh: run there as `bash -s -- DIR` over ssh,
# with DIR the project's directory relative to the user's home.
set -euo pipefail
cd "$HOME"
project="$(cd "$1" && pwd)"
user_name="$(id -un)"
if ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
    echo "deploy_pi (on the Pi): python3-venv is missing: sudo apt install python3-venv python3-lgpio" >&2
    exit 2
fi
if [ ! -x "$project/.venv/bin/python" ]; then
    python3 -m venv --system-site-packages "$project/.venv"
fi
"$project/.venv/bin/python" -m pip install --quiet --upgrade -e "$project"
if ! "$project/.venv/bin/python" -c 'import lgpio' >/dev/null 2>&1; then
    echo "deploy_pi (on the Pi): warning: lgpio is not importable: sudo apt install python3-lgpio" >&2
fi
sed -e "s|@USER@|$user_name|g" -e "s|@PROJECT@|$project|g" "$project/tools/alex.service" |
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
