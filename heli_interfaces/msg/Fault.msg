# A fault known to the injector.
uint32 id
FaultDescription description
bool active            # true while now is inside [start, start + duration)
