# What the MCAP recorder is doing.

uint8 STATE_IDLE = 0        # not recording
uint8 STATE_RECORDING = 1   # writing messages
uint8 STATE_PAUSED = 2      # a file is open, messages are not written
uint8 STATE_ERROR = 3       # the output could not be written; see message

builtin_interfaces/Time stamp    # time of the report
uint8 state                      # one of the STATE_* constants
string message                   # human-readable state; the error on STATE_ERROR
string path                      # bag folder being written, or the last one
string[] topics                  # topics being recorded
uint64[] message_counts          # messages written per topic, same order as topics
uint64 bytes_written             # bytes written to the MCAP file so far
