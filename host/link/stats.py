"""The link's counters, kept by the transport, the command channel and the
telemetry stream alike."""


class LinkStats:
    FIELDS = ("sent", "retries", "timeouts", "replies", "nacks", "unmatched",
              "telemetry", "lost_telemetry", "duplicate_telemetry", "dropped_telemetry",
              "callback_errors", "reconnects", "resets_detected", "sessions_taken")

    def __init__(self):
        for name in self.FIELDS:
            setattr(self, name, 0)

    def as_dict(self, decoder=None):
        result = dict((name, getattr(self, name)) for name in self.FIELDS)
        if decoder is not None:
            counts = decoder.stats()
            result["crc_errors"] = counts["crc"]
            result["resyncs"] = counts["rejects"]
            result["frames_in"] = counts["frames"]
            result["bytes_in"] = counts["bytes"]
            result["decoder"] = counts
        return result
