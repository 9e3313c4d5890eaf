// Box2D 2.4's profiling timers, replaced by no-ops.
//
// Why: b2World::Step times its phases for b2World::GetProfile (step,
// collide, solve, islands, TOI), some seven gettimeofday calls a step, which
// Box2D 2.4 cannot switch off. shark never reads the profile, and those
// clock reads were about half of a physics step (1 ms steps; 3-7 % of
// `shark dataset colour`, which steps the world 300 times a sample).
//
// How: libbox2d calls b2Timer's constructor, Reset and GetMilliseconds
// through its PLT, so the definitions in box2d_timer.cpp, linked into the
// executable, take their place for the whole process (ELF symbol
// interposition). The timers then read no clock and report 0 ms, so
// b2World::GetProfile gives zeros; the simulation is the same bit for bit.
#pragma once

namespace shark::sim {

// True when Box2D's timer is this one (the dynamic linker bound libbox2d's
// calls to it); world.cpp takes its address, which links it in.
bool box2d_timers_are_noops();

}  // namespace shark::sim
