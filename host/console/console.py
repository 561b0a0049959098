"""The Console: cmd.Cmd with the commands of motion.py and settings.py, what
each line becomes (a named error and the console goes on, a NACK's name)."""

import cmd
import sys
import time

from shared.errors import AlexError, OutputError

from host.console.args import UsageError
from host.console.motion import MotionCommands
from host.console.settings import SettingsCommands
from host.link.session import LinkError, LinkTimeout, NackError, OutOfRange


class Console(MotionCommands, SettingsCommands, cmd.Cmd):
    intro = "ALEX console: type help for the commands, Ctrl-D to quit, Ctrl-C stops the robot."
    prompt = "alex> "

    def __init__(self, session, speed_mm_s=150, turn_speed_deg_s=90, echo=False,
                 stdin=None, stdout=None, color_service_factory=None, clock=time):
        super().__init__(stdin=stdin, stdout=stdout)
        self.session = session
        # monotonic() and sleep() for `wait` and `sleep`: the time module, or
        # the twin's simulated time (host/sim/sim_port.py SimClock).
        self.clock = clock
        # The colour sensor is on the Pi, not behind the serial link: its
        # service is opened on the first `color` command, so a console without
        # a sensor works until someone asks for a colour.
        self.color_service_factory = color_service_factory
        self.color_service = None
        self.speed_mm_s = speed_mm_s
        self.turn_speed_deg_s = turn_speed_deg_s
        self.echo = echo
        self.failures = 0
        self.last_sample = None
        if stdin is not None:
            self.use_rawinput = False

    # -- plumbing -----------------------------------------------------------
    def say(self, text):
        self.stdout.write(text + "\n")
        self.stdout.flush()

    def fail(self, text):
        self.failures += 1
        self.stdout.flush()
        sys.stderr.write(text + "\n")
        sys.stderr.flush()

    def precmd(self, line):
        stripped = line.strip()
        at_end = stripped == "EOF" and getattr(self.stdin, "at_end", True)
        if self.echo and stripped and not at_end and not stripped.startswith("#"):
            self.say("> " + stripped)
        return line

    def onecmd(self, line):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            return False
        try:
            return super().onecmd(stripped)
        except UsageError as error:
            return self.usage_error("%s: %s" % (stripped.split()[0], error))
        except NackError as error:
            self.fail(str(error))
        except LinkTimeout as error:
            self.fail("timeout: %s" % error)
        except OutOfRange as error:
            self.fail("out of range: %s" % error)
        except LinkError as error:
            self.fail("link: %s" % error)
        except OutputError:
            raise                   # stdout is gone: nothing more can be said there
        except AlexError as error:
            self.fail("%s: %s" % (stripped.split()[0], error))
        return False

    def usage_error(self, message):
        """A line that is not a command; returns True to end the session."""
        self.fail(message)
        return False

    def emptyline(self):
        return False

    def default(self, line):
        word = line.split()[0]
        return self.usage_error("unknown command %r: type help for the list" % word)

    def do_EOF(self, line):
        if not self.use_rawinput and not getattr(self.stdin, "at_end", True):
            # the word EOF written in a script, not its end: a mistyped line
            self.fail("unknown command 'EOF': type help for the list (a script ends at its "
                      "last line; use quit to end it early)")
            return False
        if self.use_rawinput:
            self.say("")
        return True

    def do_quit(self, line):
        """quit: leave the console (the robot is stopped)."""
        return True

    do_exit = do_quit
