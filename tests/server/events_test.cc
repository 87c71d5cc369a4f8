// The event bus behind GET /v1/events: publishers never wait, slow readers lose their oldest events (and
// are told how many), the number of readers is capped, and closing wakes every reader.
#include "server/events.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace server {
namespace {

using std::chrono::milliseconds;

TEST(SseBlockTest, EachLineOfTheDataIsADataField) {
  EXPECT_EQ(SseBlock("job", "{\"id\":\"1\"}"), "event: job\ndata: {\"id\":\"1\"}\n\n");
  EXPECT_EQ(SseBlock("x", "a\nb"), "event: x\ndata: a\ndata: b\n\n");
}

TEST(EventBusTest, EveryReaderGetsEveryEventInOrder) {
  auto bus = EventBus::Create(4, 4, 16);
  EXPECT_FALSE(bus->HasSubscribers());
  auto a = bus->Subscribe("a");
  auto b = bus->Subscribe("a");
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(bus->HasSubscribers());
  bus->Publish("job", "1");
  bus->Publish("generation", "2");
  for (auto* reader : {a.get(), b.get()}) {
    const std::vector<Event> events = reader->Wait(milliseconds(0));
    ASSERT_EQ(events.size(), 2u);
    EXPECT_EQ(events[0], (Event{"job", "1"}));
    EXPECT_EQ(events[1], (Event{"generation", "2"}));
    EXPECT_TRUE(reader->Wait(milliseconds(0)).empty());
  }
}

TEST(EventBusTest, ASlowReaderLosesItsOldestEventsAndIsToldHowMany) {
  auto bus = EventBus::Create(4, 4, 3);
  auto reader = bus->Subscribe("a");
  for (int i = 0; i < 10; ++i) bus->Publish("job", std::to_string(i));  // returns at once: nobody reads
  const std::vector<Event> events = reader->Wait(milliseconds(0));
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0], (Event{"job", "7"}));
  EXPECT_EQ(events[2], (Event{"job", "9"}));
  EXPECT_EQ(reader->dropped(), 7u);
}

TEST(EventBusTest, ReadersAreCappedAndALeavingOneFreesItsPlace) {
  auto bus = EventBus::Create(2, 2, 8);
  auto a = bus->Subscribe("a");
  auto b = bus->Subscribe("a");
  EXPECT_EQ(bus->Subscribe("a"), nullptr);
  a.reset();
  EXPECT_NE(bus->Subscribe("a"), nullptr);
}

TEST(EventBusTest, OneClientGetsAtMostItsShareOfThePlaces) {
  auto bus = EventBus::Create(4, 2, 8);
  auto a1 = bus->Subscribe("10.0.0.1");
  auto a2 = bus->Subscribe("10.0.0.1");
  ASSERT_TRUE(a1 && a2);
  EXPECT_EQ(bus->Subscribe("10.0.0.1"), nullptr);  // its share is taken, the bus is not full
  auto b1 = bus->Subscribe("10.0.0.2");
  auto b2 = bus->Subscribe("10.0.0.2");
  ASSERT_TRUE(b1 && b2);
  EXPECT_EQ(bus->Subscribe("10.0.0.3"), nullptr);  // the bus is full
  a1.reset();
  EXPECT_NE(bus->Subscribe("10.0.0.1"), nullptr);
}

TEST(EventBusTest, WaitWakesOnPublishAndOnClose) {
  auto bus = EventBus::Create(2, 2, 8);
  auto reader = bus->Subscribe("a");
  std::thread publisher([&] {
    std::this_thread::sleep_for(milliseconds(50));
    bus->Publish("job", "late");
  });
  const auto start = std::chrono::steady_clock::now();
  const std::vector<Event> events = reader->Wait(milliseconds(5000));
  publisher.join();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(4000));

  std::thread closer([&] {
    std::this_thread::sleep_for(milliseconds(50));
    bus->Close();
  });
  EXPECT_TRUE(reader->Wait(milliseconds(5000)).empty());
  closer.join();
  EXPECT_TRUE(reader->closed());
  EXPECT_EQ(bus->Subscribe("a"), nullptr);  // closed: no new readers
}

}  // namespace
}  // namespace server
