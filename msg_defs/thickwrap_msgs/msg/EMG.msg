# A block of raw surface EMG samples of several channels. SI units (REP 103).
#
# samples is row-major samples x channels: samples[i * n + j], n = len(channel_names), is
# sample i of channel j, taken at header.stamp + i / sample_rate; its length is a multiple of
# n. first_sample counts each channel's samples since the stream started (0 in the first
# message), so that the next message's first_sample is this one's plus the rows it holds: a
# lost message shows as a jump. A sample the device did not deliver is NaN (the EMG chain
# drops and counts it).

std_msgs/Header header         # stamp of the first sample (row 0)
string[] channel_names         # one per column, e.g. the muscle under the electrode
float64 sample_rate            # samples per second of each channel [Hz]
uint64 first_sample            # index of row 0 since the stream started [-]
float64[] samples              # raw EMG, row-major samples x channels [V]
