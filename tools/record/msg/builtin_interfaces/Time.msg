# An instant: seconds and nanoseconds (nanosec < 1e9) since an epoch.
int32 sec
uint32 nanosec
